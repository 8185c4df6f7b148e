"""The Python MuJoCo engine's bound, re-measured: a last-bit change of one model number moves the 20 s walk by less
than the bound tests/conformance/test_python_engine.py holds the Python engine to, and by more than nothing."""
import sys
from pathlib import Path

import pytest

import locotest
from locotest import analysis
from helpers import mujoco_python

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "conformance"))
from test_python_engine import BOUND, LAST_BIT_CHANGES  # noqa: E402

NAME = "mujoco-python-bound"


@pytest.fixture(scope="module", autouse=True)
def registered():
    mujoco_python().register_mujoco_python(NAME, replace=True)
    yield
    locotest.unregister_engine(NAME)


def walk(engine, **options):
    w = locotest.World(engine, **options)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(20.0, stop_on_fall=True)
    return w, c, rec


@pytest.mark.skipif("mujoco" not in locotest.engines(), reason="needs the C++ mujoco adapter to compare with")
def test_a_last_bit_change_stays_within_the_bound():
    _, _, ref = walk("mujoco")
    distances = []
    for e in LAST_BIT_CHANGES:
        w, c, rec = walk(NAME, contact_mass=5.0 * (1 + e))
        assert not w.fallen(c)
        distances.append(analysis.motion_distance(rec, ref, first_step=5, steps=10, hz=30))
    print("\nlast-bit changes " + ", ".join(f"{e:+.0e}: {d:.2e}" for e, d in zip(LAST_BIT_CHANGES, distances)))
    assert 0 < max(distances) < BOUND
