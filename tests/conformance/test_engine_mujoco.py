"""What only the MuJoCo adapter promises: its identity, a rule across two options, reduced coordinates that keep a
recorded state's joint coordinates, a blow-up reported rather than reset, and its documented alternative
joint models walking. Every engine-generic check (model, torque signs, stops, contacts, set_state, options by
their effect) is in tests/conformance/."""

import re
from pathlib import Path

import numpy as np
import pytest

import locotest

pytestmark = pytest.mark.skipif("mujoco" not in locotest.engines(), reason="this build has no mujoco adapter")

HAVE_ODE = "ode" in locotest.engines()


def pinned_mujoco():
    """The version pyproject.toml pins, once in build-system.requires and once in dependencies."""
    pins = set(re.findall(r'"mujoco==([0-9.]+)"', (Path(__file__).parents[2] / "pyproject.toml").read_text()))
    assert len(pins) == 1, f"pyproject.toml pins mujoco as {sorted(pins)}: build and run must agree"
    return pins.pop()


def test_engine_info():
    info = locotest.World(engine="mujoco").engine_info
    assert info["name"] == "mujoco"
    # built against the pinned MuJoCo, and running on it (the stored state hashes are that version's)
    assert info["library"] == f"MuJoCo {pinned_mujoco()}"
    assert locotest.build_info()["libraries"]["mujoco"] == f"MuJoCo {pinned_mujoco()}"
    mujoco = pytest.importorskip("mujoco")
    assert mujoco.__version__ == pinned_mujoco()
    assert info["precision"] == "double"
    assert info["solver"].startswith("Newton, pyramidal cone, euler")


@pytest.mark.parametrize("options,pattern", [
    # single values are checked against their declarations for every engine (tests/conformance/)
    (dict(contact_timeconst=0.01), r"go together"),
])
def test_bad_option_values(options, pattern):
    with pytest.raises(ValueError, match=pattern):
        locotest.World(engine="mujoco", **options)


@pytest.mark.skipif(not HAVE_ODE, reason="needs the ode engine as the reference")
def test_recorded_bipv3_state_keeps_its_joint_coordinates():
    # the transcribed state file has rotations and rates slightly off the ankles' and knees' reachable set
    # (~3e-7 rad, ~3e-5 rad/s); MuJoCo's joints keep the reachable part, ODE takes the bodies verbatim
    wm, wo = locotest.World(engine="mujoco"), locotest.World(engine="ode")
    cm, co = wm.add_character("bipv3"), wo.add_character("bipv3")
    np.testing.assert_allclose(wm.joint_angles(cm), wo.joint_angles(co), rtol=0, atol=1e-12)
    d = np.abs(wm.body_states(cm) - wo.body_states(co))
    assert d[:, :7].max() < 1e-6 and d[:, 7:].max() < 1e-4
    upper = [i for i, n in enumerate(wm.body_names(cm)) if "Foot" not in n and "Toes" not in n and "LowerLeg" not in n]
    assert d[upper].max() < 1e-12


def test_a_blow_up_is_reported_and_poisons_the_engine(tmp_path, monkeypatch, capfd):
    # MuJoCo would reset the data silently on a bad acceleration; the adapter turns that off and reports it
    monkeypatch.chdir(tmp_path)
    w = locotest.World(engine="mujoco")
    c = w.add_character("instant")
    # the largest torque the API passes (1e9 N m), and the speed check out of the way so MuJoCo's own sees it
    w.max_speed = 1e12
    w.set_joint_torques(c, np.full((w.joint_angles(c).shape[0], 3), 1e9))
    # the adapter's log handler keeps MuJoCo's warning for the message, off the console and out of MuJoCo's
    # default log file
    with pytest.raises(locotest.SimulationDivergedError, match=r"numerical blow-up: .*QACC"):
        w.step(10)
    out, err = capfd.readouterr()
    assert "QACC" not in out + err and not (tmp_path / "MUJOCO_LOG.TXT").exists()
    with pytest.raises(RuntimeError, match="unusable"):
        w.step(1)


# the nine styles on this engine are tested with every other engine in tests/study/test_walking.py


@pytest.mark.parametrize("options", [dict(ball_joint="hinges", armature=0.001),
                                     dict(stop_axes="motor", cardan_branch="principal")],
                         ids=["hinge-chain", "ode-stops"])
def test_the_documented_alternatives_walk_too(options):
    w = locotest.World(engine="mujoco", **options)
    c = w.add_character("instant", controller="normal")
    w.run(20.0, stop_on_fall=True)
    assert not w.fallen(c) and w.controller(c).cycle >= 30
