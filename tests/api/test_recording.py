"""A Recording's arrays: their shapes and what they hold."""
import numpy as np
import pytest

import locotest


def test_recording_arrays():
    w = locotest.World()
    c = w.add_character("bipv3", controller="normal")
    rec = w.record(c, hz=30)
    w.run(2.0)
    n = len(rec)
    assert n == 61
    assert rec.com_world.shape == (n, 16, 3) and rec.com_root.shape == (n, 16, 3)
    assert rec.grf.shape == (n, 2, 3) and rec.stance.shape == (n,)
    assert set(np.unique(rec.stance)) <= {0, 1}
    # the root's own COM is the origin of the root frame
    assert np.abs(rec.com_root[:, 0]).max() < 1e-12
    # standing on the ground, the feet carry the weight on average
    assert np.mean(rec.grf[:, :, 1].sum(axis=1)) == pytest.approx(70.4 * 9.8, rel=0.15)


def _dense_and_30hz(engine="ode", seconds=0.6):
    """A recording every physics step and one at 30 Hz of the same walk, both started after 0.5 s."""
    w = locotest.World(engine)
    c = w.add_character("instant", controller="normal")
    w.run(0.5)
    dense = w.record(c, hz=1.0 / w.dt)
    sparse = w.record(c, hz=30.0)
    w.run(seconds)
    return dense, sparse


def test_grf_mean_is_the_mean_over_the_steps_since_the_previous_frame():
    dense, sparse = _dense_and_30hz()
    g, m = np.asarray(sparse.grf), np.asarray(sparse.grf_mean)
    assert m.shape == g.shape == (len(sparse), 2, 3)
    step = {float(t): k for k, t in enumerate(dense.time)}
    at = [step[float(t)] for t in sparse.time]
    # grf is the frame's own step, as before; grf_mean the mean of the steps after the previous frame up to it
    np.testing.assert_array_equal(g, dense.grf[at])
    np.testing.assert_array_equal(m[0], g[0])
    for i in range(1, len(sparse)):
        steps = dense.grf[at[i - 1] + 1:at[i] + 1]
        assert len(steps) in (66, 67)
        np.testing.assert_allclose(m[i], steps.mean(axis=0), rtol=1e-12, atol=1e-9, err_msg=f"frame {i}")
    # the per-step force swings about that mean: the frame's one step is not it
    assert np.abs(g[1:] - m[1:])[:, :, 1].max() > 50.0


def test_grf_mean_of_a_recording_every_step_is_its_grf_bit_for_bit():
    dense, _ = _dense_and_30hz(seconds=0.2)
    assert np.asarray(dense.grf_mean).tobytes() == np.asarray(dense.grf).tobytes()


def test_the_drawn_ground_force_is_the_mean_over_the_frame_interval():
    from locotest.scene import GRF_WINDOW, Sampler
    dense, sparse = _dense_and_30hz()
    assert Sampler(dense).grf_window == GRF_WINDOW == 1 / 30
    dt = float(dense.dt)
    # every step recorded: the mean of the steps in the window before the instant
    k, t = 20, float(dense.time[-50])
    drawn = Sampler(dense, grf_window=k * dt).at(t).grf
    np.testing.assert_allclose(drawn, dense.grf[-50 - k + 1:len(dense) - 49].mean(axis=0), rtol=1e-6, atol=1e-6)
    # at 30 Hz, over a frame's own interval: that frame's mean; at a frame's time over a longer window, the
    # frames' means weighted by how much of their intervals it holds
    ts, m = np.asarray(sparse.time), np.asarray(sparse.grf_mean)
    for i in (3, 8):
        np.testing.assert_allclose(Sampler(sparse, grf_window=ts[i] - ts[i - 1]).at(ts[i]).grf, m[i],
                                   rtol=1e-9, atol=1e-6)
        w = ts[i] - ts[i - 2]
        np.testing.assert_allclose(Sampler(sparse, grf_window=w).at(ts[i]).grf,
                                   (m[i] * (ts[i] - ts[i - 1]) + m[i - 1] * (ts[i - 1] - ts[i - 2])) / w,
                                   rtol=1e-9, atol=1e-6)
    # held at the ends: before the first frame its own, after the last the last one's
    np.testing.assert_allclose(Sampler(sparse).at(ts[0] - 1.0).grf, m[0], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(Sampler(sparse).at(ts[-1] + 1.0).grf, m[-1], rtol=1e-9, atol=1e-6)
    for bad in (0.0, -1.0, float("nan"), "1", True):
        with pytest.raises(ValueError, match="grf_window"):
            Sampler(sparse, grf_window=bad)
