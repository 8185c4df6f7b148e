"""The analysis on synthetic motions with known answers."""
import numpy as np
import pytest

from locotest import analysis


class Fake(dict):
    """A recording-like object from arrays."""
    __getattr__ = dict.__getitem__


def synthetic(hz=30.0, step=0.6, steps=20, bodies=5, offset=0.0, height=1.7, shift=0.0):
    t = np.arange(0, steps * step, 1.0 / hz) + shift
    clock = np.clip((t - shift) / step, 0, None)
    cycle = np.floor(clock).astype(int)
    phase = clock - cycle
    k = np.arange(bodies)
    com = np.stack([np.sin(2 * np.pi * clock[:, None] / 2 + k), np.cos(np.pi * clock[:, None] + k) + 1.0,
                    0.1 * k + 0 * clock[:, None]], axis=2) + offset
    root = np.stack([0 * t, 0.9 + 0 * t, 1.0 * (t - shift)], axis=1)
    return Fake(time=t, cycle=cycle, phase=phase, com_root=com, root_position=root, height=height)


def test_identical_motions_have_zero_distance():
    a = synthetic()
    assert analysis.motion_distance(a, a) == 0.0


def test_rigid_offset_gives_offset_over_height():
    a = synthetic()
    b = synthetic(offset=np.array([0.03, 0.0, 0.04]))  # |delta| = 0.05 m on every link
    assert analysis.motion_distance(b, a) == pytest.approx(0.05 / 1.7, rel=1e-12)


def test_resampling_preserves_a_motion():
    # the same motion recorded at 30 Hz and at 240 Hz compares as nearly identical after alignment
    a, b = synthetic(hz=30.0), synthetic(hz=240.0)
    assert analysis.motion_distance(a, b) < 2e-3


def test_alignment_removes_a_time_shift():
    a, b = synthetic(), synthetic(shift=0.37)
    assert analysis.motion_distance(a, b) < 2e-3


def test_speed_and_step_duration():
    a = synthetic(step=0.5, steps=30)
    assert analysis.mean_step_duration(a) == pytest.approx(0.5, abs=1e-9)
    assert analysis.mean_speed(a) == pytest.approx(1.0, abs=1e-9)


def test_link_distance_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="same shape|one shape"):
        analysis.link_distance(np.zeros((3, 2, 3)), np.zeros((3, 4, 3)), 1.7)


def test_uncovered_steps_are_an_error():
    a = synthetic(steps=8)
    with pytest.raises(ValueError, match="covers gait steps .* needs about .* s of walk"):
        analysis.motion_distance(a, a)


def test_gait_measures_of_a_real_walk():
    import locotest
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=60)
    w.run(8.0)
    g = analysis.gait_measures(rec)
    steady = g[g.step >= 4]
    assert len(steady) >= 8
    assert steady.duration.mean() == pytest.approx(0.6, abs=0.01)
    # the speed per step averages to the walk's speed, and a step covers speed x duration
    assert steady.speed.mean() == pytest.approx(0.77, abs=0.05)
    assert steady.step_length.mean() == pytest.approx(0.77 * 0.6, rel=0.1)
    assert 0.05 < steady.step_width.mean() < 0.3
    assert (steady.duty_factor > 0.8).all()
    assert list(steady.stance[:2]) in (["left", "right"], ["right", "left"])


def test_joint_curve_shapes():
    import locotest
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(12.0)
    assert analysis.joint_curve(rec, "lKnee", per="step", count=6, frames=40).shape == (6, 40)
    knee = analysis.joint_curve(rec, "lKnee", per="stride", count=3, frames=40)
    assert knee.shape == (3, 40)
    # the knee flexes in swing (second half of a stride that starts on the left foot)
    assert knee[:, 20:].max() > knee[:, :20].max()
    with pytest.raises(ValueError):
        analysis.joint_curve(rec, "lKnee", per="cycle")
