"""The MuJoCo adapter: the model is the character description, the state round-trips, the styles walk."""

import re
from pathlib import Path

import numpy as np
import pytest

import locotest

pytestmark = pytest.mark.skipif("mujoco" not in locotest.engines(), reason="this build has no mujoco adapter")

STYLES = ["inplace", "normal", "happy", "sneak", "chicken", "drunken", "jump", "snake", "wire"]
HAVE_ODE = "ode" in locotest.engines()
DEFAULTS = {
    "gravity": -9.8, "integrator": "euler", "solver": "newton", "cone": "pyramidal", "iterations": 100,
    "ls_iterations": 50, "tolerance": 1e-10, "friction": -1.0, "contact_mass": 5.0, "contact_timeconst": 0.0,
    "contact_dampratio": 0.0, "contact_dmin": 0.99, "contact_dmax": 0.99, "contact_width": 0.001,
    "contact_midpoint": 0.5, "contact_power": 2.0, "limit_timeconst": 0.001, "limit_dampratio": 1.0,
    "limit_dmin": 0.99, "limit_dmax": 0.99, "limit_width": 0.001, "ball_joint": "ball",
    "cardan_branch": "nearest", "stop_axes": "gradient", "armature": 0.0,
}


# -- the engine and its options ---------------------------------------------------------------------------

def pinned_mujoco():
    """The version pyproject.toml pins, once in build-system.requires and once in dependencies."""
    pins = set(re.findall(r'"mujoco==([0-9.]+)"', (Path(__file__).parents[1] / "pyproject.toml").read_text()))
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


def test_options_report_every_default():
    assert locotest.World(engine="mujoco").options == DEFAULTS


def test_options_are_applied_and_reported():
    o = locotest.World(engine="mujoco", integrator="implicitfast", solver="cg", cone="elliptic", iterations=30,
                       contact_mass=8.0, ball_joint="hinges", armature=0.001).options
    assert (o["integrator"], o["solver"], o["cone"], o["iterations"]) == ("implicitfast", "cg", "elliptic", 30)
    assert o["contact_mass"] == 8.0 and o["ball_joint"] == "hinges" and o["armature"] == 0.001


@pytest.mark.parametrize("options,pattern", [
    # single values are checked against their declarations for every engine (tests/engine_conformance)
    (dict(contact_timeconst=0.01), r"go together"),
])
def test_bad_option_values(options, pattern):
    with pytest.raises(ValueError, match=pattern):
        locotest.World(engine="mujoco", **options)


# -- the model is the character description ------------------------------------------------------------
# add_character itself compares the compiled mjModel with the description (masses and principal inertias to
# 1e-9, CM at the body origin, principal axes = body axes, one hinge per joint coordinate with the given axes and
# anchors) and throws otherwise; these tests check what the World reads back.

@pytest.mark.parametrize("character", ["instant", "bipv3"])
def test_mass_and_layout_match_the_description(character):
    w = locotest.World(engine="mujoco")
    c = w.add_character(character)
    s = locotest._core.character_summary(locotest.character_path(character))
    assert w.body_masses(c).sum() == pytest.approx(s["total_mass"], abs=1e-9)
    assert len(w.body_names(c)) == 16 and len(w.joint_names(c)) == 15


@pytest.mark.skipif(not HAVE_ODE, reason="needs the ode engine as the reference")
@pytest.mark.parametrize("character,start", [("instant", "default"), ("instant", "identity"), ("bipv3", "identity")])
def test_initial_pose_is_the_pose_given(character, start):
    # ODE sets body states verbatim, so its read-back is the pose the World asked for
    wm, wo = locotest.World(engine="mujoco"), locotest.World(engine="ode")
    cm = wm.add_character(character, start=start, position=(0.3, 1.2, -0.4), heading=0.7)
    co = wo.add_character(character, start=start, position=(0.3, 1.2, -0.4), heading=0.7)
    np.testing.assert_allclose(wm.body_states(cm), wo.body_states(co), rtol=0, atol=1e-9)
    np.testing.assert_allclose(wm.joint_angles(cm), wo.joint_angles(co), rtol=0, atol=1e-9)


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


def test_set_state_round_trips():
    w = locotest.World(engine="mujoco")
    c = w.add_character("instant", controller="normal")
    w.step(3000)
    s = w.body_states(c)
    w.set_state(c, s)
    np.testing.assert_allclose(w.body_states(c), s, rtol=0, atol=1e-9)


def test_adding_a_character_keeps_the_others_state():
    # in a shared engine world the model is rebuilt and recompiled for every new character
    w = locotest.World(engine="mujoco", shared_world=True)
    a = w.add_character("instant", controller="normal")
    w.step(2000)
    before = w.body_states(a)
    b = w.add_character("bipv3", controller="normal")
    np.testing.assert_allclose(w.body_states(a), before, rtol=0, atol=1e-12)
    w.run(5.0, stop_on_fall=True)
    assert not w.fallen(a) and not w.fallen(b)


def test_threads_give_the_same_bits_and_one_model_the_same_motion():
    def run(threads, shared):
        w = locotest.World(engine="mujoco", threads=threads, shared_world=shared)
        cs = [w.add_character("instant", controller=style) for style in ("normal", "sneak", "chicken")]
        w.step(2000)
        return w.state_hash(), np.array([w.body_states(c) for c in cs])
    (h1, s1), (h2, _), (_, s3) = run(1, False), run(2, False), run(1, True)
    assert h1 == h2
    # one mjModel for all three: they do not touch, so only the solver's rounding differs
    np.testing.assert_allclose(s3, s1, rtol=0, atol=1e-7)


# -- contacts, forces, errors -----------------------------------------------------------------------------

def test_ground_carries_the_resting_figure():
    w = locotest.World(engine="mujoco")
    c = w.add_character("instant", start="identity")
    w.step(16000)  # 8 s: fallen and at rest
    ct = w.contacts(c)
    weight = 9.8 * w.body_masses(c).sum()
    total = ct["force"].sum(axis=0)
    assert total[1] == pytest.approx(weight, rel=0.05), f"ground carries {total[1]:.1f} N of {weight:.1f} N"
    assert np.all(ct["force"][:, 1] > -1e-9), "the ground pulled a body down"
    assert np.abs(ct["point"][:, 1]).max() < 0.005, "contact points off the ground plane"


def test_controller_torques_act_on_the_bodies():
    # a constant joint torque on a held figure: +tau on the parent, -tau on the child turns the child about -tau
    w = locotest.World(engine="mujoco", gravity=0.0)
    c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    tau = np.zeros((len(names), 3))
    tau[names.index("lKnee")] = (-5.0, 0, 0)
    w.set_joint_torques(c, tau)
    w.step(200)
    assert w.joint_angles(c)[names.index("lKnee"), 0] > 0.05
    np.testing.assert_allclose(w.body_positions(c)[0], (0, 2.0, 0), atol=1e-12)


def test_a_blow_up_is_reported_and_poisons_the_engine(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    w = locotest.World(engine="mujoco")
    c = w.add_character("instant")
    w.set_joint_torques(c, np.full((w.joint_angles(c).shape[0], 3), 1e12))
    # the adapter's log handler keeps MuJoCo's warning for the message, off the console and out of MuJoCo's
    # default log file
    with pytest.raises(locotest.SimulationDivergedError, match=r"numerical blow-up: .*QACC"):
        w.step(10)
    out, err = capfd.readouterr()
    assert "QACC" not in out + err and not (tmp_path / "MUJOCO_LOG.TXT").exists()
    with pytest.raises(RuntimeError, match="unusable"):
        w.step(1)


# the nine styles on this engine are tested with every other engine in tests/test_walking.py


@pytest.mark.parametrize("options", [dict(ball_joint="hinges", armature=0.001),
                                     dict(stop_axes="motor", cardan_branch="principal")],
                         ids=["hinge-chain", "ode-stops"])
def test_the_documented_alternatives_walk_too(options):
    w = locotest.World(engine="mujoco", **options)
    c = w.add_character("instant", controller="normal")
    w.run(20.0, stop_on_fall=True)
    assert not w.fallen(c) and w.controller(c).cycle >= 30
