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
