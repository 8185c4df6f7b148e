"""What only the Bullet adapter promises: its identity, and that its stops end where ODE's do. Every
engine-generic check (torque signs, stops, contacts, friction, options by their effect and by their
declarations) is in tests/conformance/."""
import numpy as np
import pytest

import locotest

pytestmark = pytest.mark.skipif("bullet" not in locotest.engines(), reason="this build has no bullet adapter")

DT = 0.0005


def test_engine_info():
    info = locotest.World(engine="bullet").engine_info
    assert info == {"name": "bullet", "library": "Bullet 3.24", "solver": "btSequentialImpulseConstraintSolver",
                    "precision": "double"}


# single option values are checked against their declarations for every engine (tests/conformance/)


def _driven(engine, joint, torque_axis, seconds=2.0):
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    j = names.index(joint)
    tau = np.zeros((len(names), 3))
    tau[j] = -40.0 * np.asarray(torque_axis, float)  # the child turns about +torque_axis
    w.set_joint_torques(c, tau)
    w.step(int(round(seconds / DT)))
    return w.joint_angles(c)[j]


# ODE's joint semantics on Bullet: not only does a stop hold (the conformance suite checks that on every engine),
# the pose where a driven joint comes to rest is ODE's
@pytest.mark.parametrize("joint,axis,expected", [
    ("lKnee", (1, 0, 0), (2.5, 0, 0)),
    ("lKnee", (-1, 0, 0), (0.0, 0, 0)),
    ("rElbow", (0, 1, 0), (-2.7, 0, 0)),       # the elbow axis is -y
    # docs/controller.md, Q1: a torque about the foot's z ends with the foot turned about both ankle axes, as in ODE
    ("lAnkle", (0, 0, 1), (-0.75, 0.75, 0)),
    ("lAnkle", (0, 0, -1), (-0.75, 0.75, 0)),
])
def test_hard_stops_end_where_ode_ends(joint, axis, expected):
    a = _driven("bullet", joint, axis)
    assert np.allclose(a, expected, atol=2e-3), f"{joint}: {a}"


# the nine styles on this engine are tested with every other engine in tests/study/test_walking.py


def _sideways_per_step(engine):
    """Every physics step of half a second of instant's normal walk, after 1.5 s: the feet's sideways (x) and
    vertical ground forces, and where a foot carries weight."""
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character("instant", controller="normal")
    w.run(1.5)
    rec = w.record(c, hz=1.0 / DT)
    w.run(0.5)
    g = np.asarray(rec.grf)
    return g[:, :, 0], g[:, :, 1], g[:, :, 1] > 100.0


def _median_ratio(side, up):
    loaded = up > 100.0
    return float(np.median(np.abs(side[loaded]) / up[loaded]))


# docs/engines.md#bullet (ground forces per step): a loaded foot's sideways force swings within a cycle of a few
# physics steps, far more on Bullet than on ODE, while its mean over a 30 Hz frame's interval stays small
def test_sideways_ground_force_chatters_per_step_and_averages_out():
    side, up, on = _sideways_per_step("bullet")
    both = on[1:] & on[:-1]
    flips = np.mean((np.sign(side[1:]) != np.sign(side[:-1]))[both])
    assert flips > 0.4, f"the sideways force changed sign on only {flips:.2f} of the steps"
    per_step = _median_ratio(side, up)
    frame = int(round(1 / (30 * DT)))
    k = len(side) // frame
    mean = lambda x: x[:k * frame].reshape(k, frame, 2).mean(axis=1)
    over_frame = _median_ratio(mean(side), mean(up))
    assert over_frame < 0.4 * per_step, f"per step {per_step:.3f}, over a frame {over_frame:.3f}"
    ode_side, ode_up, _ = _sideways_per_step("ode")
    ode_per_step = _median_ratio(ode_side, ode_up)
    assert per_step > 2 * ode_per_step, f"bullet {per_step:.3f} against ode {ode_per_step:.3f} per step"


def _tilt_and_ratio(g):
    """Over the frames where a foot carries weight: the median |sideways| / vertical force, and the median change
    of the force's tilt (degrees) from one frame to the next where it carries weight in both."""
    side, up = g[:, :, 0], g[:, :, 1]
    on = up > 100.0
    tilt = np.degrees(np.arctan2(side, np.maximum(up, 1e-9)))
    both = on[1:] & on[:-1]
    return float(np.median(np.abs(side[on]) / up[on])), float(np.median(np.abs(np.diff(tilt, axis=0))[both]))


# what a 30 Hz video and the viewer draw (docs/visualisation.md#videos): each frame's mean force over its interval,
# from the recording's grf_mean, steady where the force of the one step a frame falls on tilts from frame to frame
def test_the_drawn_30_hz_ground_force_does_not_chatter():
    from locotest.scene import Sampler, instants
    w = locotest.World(engine="bullet", dt=DT)
    c = w.add_character("instant", controller="normal")
    w.run(1.5)
    dense = w.record(c, hz=1.0 / DT)
    rec = w.record(c, hz=30.0)
    w.run(2.0)
    s = Sampler(rec, grf_window=1 / 30)
    drawn = np.array([s.at(float(t)).grf for t in instants([rec], 30.0, None, None)])
    per_step, per_step_tilt = _tilt_and_ratio(np.asarray(dense.grf))
    one_step, one_step_tilt = _tilt_and_ratio(np.asarray(rec.grf))
    ratio, tilt = _tilt_and_ratio(drawn)
    assert one_step > 0.15 and one_step_tilt > 8.0, f"one step a frame: ratio {one_step:.3f}, tilt {one_step_tilt:.1f}°"
    assert ratio < 0.25 * per_step and ratio < 0.25 * one_step, f"drawn {ratio:.3f}, per step {per_step:.3f}"
    assert tilt < 0.1 * one_step_tilt and tilt < 0.1 * per_step_tilt, f"drawn tilts {tilt:.2f}° a frame"
