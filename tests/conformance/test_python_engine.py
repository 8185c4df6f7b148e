"""An engine written in Python behind the engine interface, end to end: examples/python_engine/mujoco_python.py
(MuJoCo through its Python package, not the C++ adapter) registered at run time, walking through the
unchanged controller, and the conformance suite's torque-sign check catching a scratch engine with the sign
turned round."""
import time

import mujoco
import numpy as np
import pytest

import locotest
from locotest import analysis
from helpers import mujoco_python

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import test_joints  # noqa: E402  (the conformance suite's checks, run here on this engine)

OPTIONS, MujocoPythonEngine, register_mujoco_python = (getattr(mujoco_python(), n) for n in
                                                     ("OPTIONS", "MujocoPythonEngine", "register_mujoco_python"))

NAME = "mujoco-python"
WRONG_SIGN = "scratch-wrong-torque-sign"
PROBE = "scratch-mujoco-python-probe"
HAVE_CPP_MUJOCO = "mujoco" in locotest.engines()
BUILT_IN = [e for e in locotest.engines() if locotest.engine_info(e)["origin"] == "built in"]

# The motion distance of the 20 s normal walk on instant to the C++ mujoco adapter (the study's: every
# link's COM in the root frame, steps 5-15, time-aligned, / height). Measured: 0 -- the Python engine builds
# the same mjModel and does the same arithmetic in the same order, so the two walk bit for bit. The bound is
# not 0: an equivalent rewrite that changes the last bits (another summation order, another numpy) is still
# the same engine, and the walk amplifies a last-bit change: contact_mass x (1 + e) for e = -1e-12, 4e-15,
# 1e-14 and 1e-12 gave 8.2e-3, 1.1e-3, 8.1e-4 and 9.1e-4 (tests/study/test_python_engine_bound.py
# re-measures them). The bound is twice the largest; the study's cross-engine distances start
# at 1.2e-2 (Bullet vs ODE); the torque sign turned round (WrongTorqueSign) does not walk at all: a forearm
# passes the World's 100 m/s limit at 0.23 s.
LAST_BIT_CHANGES = (-1e-12, 4e-15, 1e-14, 1e-12)
BOUND = 2 * 8.2e-3


class WrongTorqueSign(MujocoPythonEngine):
    """The scratch engine: -tau on the parent and +tau on the child, the convention turned round."""

    def add_joint_torques(self, character, torques):
        super().add_joint_torques(character, -np.asarray(torques))


class EngineFailure(Exception):
    """Raised by a scratch engine inside step(); World.step must surface it as itself."""


class FailsOnStep(MujocoPythonEngine):
    def step(self, dt):
        if self.d.time >= 0.01:
            raise EngineFailure(f"scratch failure at t = {self.d.time:.4f} s")
        super().step(dt)


made = []  # the engine objects the probe's factory made, newest last


def probe_factory(options):
    made.append(MujocoPythonEngine(options))
    return made[-1]


@pytest.fixture(scope="module", autouse=True)
def registered():
    register_mujoco_python(NAME, replace=True)
    register_mujoco_python(WRONG_SIGN, replace=True, engine_class=WrongTorqueSign)
    locotest.register_engine(PROBE, probe_factory, options=OPTIONS, replace=True)
    yield
    for name in (NAME, WRONG_SIGN, PROBE):
        locotest.unregister_engine(name)


# -- registration ---------------------------------------------------------------------------------------

def test_registered_by_name():
    assert NAME in locotest.engines()
    info = locotest.engine_info(NAME)
    assert info["origin"] == "python" and info["concurrent"] is False
    assert "MuJoCo" in info["library"] and "Python" in info["library"]
    w = locotest.World(NAME)
    assert w.engine == NAME and w.engine_info["name"] == NAME
    assert w.options == {o["name"]: o["default"] for o in OPTIONS}
    assert [o["name"] for o in locotest.engine_options(NAME)] == [o["name"] for o in OPTIONS]


def test_its_worlds_step_one_at_a_time():
    # a Python engine takes the GIL: its worlds never get a thread pool, and step_worlds steps them in turn
    w = locotest.World(NAME, threads=4)
    assert w.threads == 1
    worlds = [locotest.World(NAME) for _ in range(2)]
    for x in worlds:
        x.add_character("instant", controller="normal")
    locotest.step_worlds(worlds, 50, threads=2)
    assert [x.steps_taken for x in worlds] == [50, 50]
    assert worlds[0].state_hash() == worlds[1].state_hash()


# -- the same character as the C++ adapter --------------------------------------------------------------

@pytest.mark.skipif(not HAVE_CPP_MUJOCO, reason="needs the C++ mujoco adapter to compare with")
@pytest.mark.parametrize("character", ["instant", "bipv3"])
def test_same_model_and_initial_pose_as_the_cpp_adapter(character):
    ref = locotest.World("mujoco")
    r = ref.add_character(character)
    w = locotest.World(NAME)
    c = w.add_character(character)
    mass, inertia = w.engine_mass_properties(c)
    assert np.allclose(mass, w.body_masses(c), rtol=0, atol=1e-9)
    assert np.allclose(inertia, w.body_inertias(c), rtol=1e-9, atol=1e-12)
    assert w.degrees_of_freedom(c) == ref.degrees_of_freedom(r) == 37
    assert np.abs(w.body_states(c) - ref.body_states(r)).max() < 1e-9
    w.fix_root(c)
    ref.fix_root(r)
    assert w.degrees_of_freedom(c) == 31
    assert np.abs(w.body_states(c) - ref.body_states(r)).max() < 1e-9


def test_set_state_round_trips():
    w = locotest.World(NAME)
    c = w.add_character("instant", controller="normal")
    w.step(600)
    states = w.body_states(c)
    w.step(100)
    w.set_state(c, states)
    # a reduced-coordinate engine keeps the reachable part of a state: a state it produced is reachable
    assert np.abs(w.body_states(c) - states).max() < 1e-9


@pytest.mark.skipif(not HAVE_CPP_MUJOCO, reason="needs the C++ mujoco adapter to compare with")
@pytest.mark.parametrize("joint,axis", [("lHip", (1, 0, 0)), ("lHip", (0, 0, -1)), ("lShoulder", (0, 0, 1)),
                                        ("lKnee", (1, 0, 0)), ("lAnkle", (0, 0, 1))])
def test_stops_hold_as_in_the_cpp_adapter(joint, axis):
    # 40 N m into a stop for 0.5 s, root held, no gravity: ball joints meet the original's soft Euler-motor
    # stops (springs applied as torques, here in numpy), hinges and universals MuJoCo's hard limits
    def driven(engine):
        w = locotest.World(engine, gravity=0.0)
        c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
        w.fix_root(c)
        names = w.joint_names(c)
        tau = np.zeros((len(names), 3))
        tau[names.index(joint)] = -40.0 * np.asarray(axis, float)  # the child turns about +axis
        w.set_joint_torques(c, tau)
        w.step(1000)
        return w.joint_angles(c)[names.index(joint)], w.joint_limits(c)[names.index(joint)]

    a, lim = driven(NAME)
    ref, _ = driven("mujoco")
    # the joint went far, into its stops (lHip about x ends 0.02 rad past its soft stop at 1.3; without the
    # stops it would spin on): the two engines meet them alike
    assert np.abs(a).max() > 0.5
    # measured: 0 for the hard stops, up to 6e-13 rad for the soft ones (numpy's arithmetic, not Eigen's)
    assert np.abs(a - ref).max() < 1e-9, f"{joint}: {a} vs the C++ adapter's {ref}"


@pytest.mark.skipif(not HAVE_CPP_MUJOCO, reason="needs the C++ mujoco adapter to compare with")
def test_contacts_are_the_cpp_adapters():
    # two characters in one engine world: each gets its own contacts, the ground's force on its bodies
    worlds = {}
    for engine in (NAME, "mujoco"):
        w = locotest.World(engine, shared_world=True)
        w.add_character("instant", controller="normal")
        w.add_character("bipv3", controller="normal", offset=(3.0, 0.0, 0.0))
        w.step(1500)
        worlds[engine] = w
    for c in (0, 1):
        ours, ref = worlds[NAME].contacts(c), worlds["mujoco"].contacts(c)
        assert len(ours["body"]) > 0 and ours["body"].tolist() == ref["body"].tolist()
        assert np.abs(ours["point"] - ref["point"]).max() < 1e-9
        # measured: 0 on instant; 7e-10 N on bipv3, whose recorded start state (a hair off its reachable set)
        # goes through numpy's least squares instead of Eigen's SVD, 2e-16 apart, and drifts from there
        assert np.abs(ours["force"] - ref["force"]).max() < 1e-6
        assert ours["force"][:, 1].sum() > 0  # the ground pushes up


# -- the walk -------------------------------------------------------------------------------------------

def walk(engine, seconds=20.0, **options):
    w = locotest.World(engine, **options)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    t0 = time.perf_counter()
    w.run(seconds, stop_on_fall=True)
    return w, c, rec, time.perf_counter() - t0


@pytest.mark.skipif(not HAVE_CPP_MUJOCO, reason="needs the C++ mujoco adapter to compare with")
def test_walks_instant_normal_for_20_s_close_to_the_cpp_adapter():
    w, c, rec, wall = walk(NAME)
    assert not w.fallen(c), f"fell at {w.fall_time(c):.2f} s after {w.controller(c).cycle} steps"
    assert w.controller(c).cycle >= 30
    ref_w, ref_c, ref, ref_wall = walk("mujoco")
    d = analysis.motion_distance(rec, ref, first_step=5, steps=10, hz=30)
    print(f"\n{NAME}: 20 s walk in {wall:.1f} s wall (C++ mujoco: {ref_wall:.1f} s); "
          f"motion distance to the C++ mujoco adapter {d:.3e} (bound {BOUND:.1e}); "
          f"same bits: {w.state_hash() == ref_w.state_hash()}")
    assert np.isfinite(d) and d < BOUND, f"distance {d:.3e} to the C++ mujoco adapter; bound {BOUND:.1e}"


# -- errors and options ---------------------------------------------------------------------------------

def test_an_error_inside_the_engine_surfaces_as_itself():
    locotest.register_engine("scratch-fails-on-step", FailsOnStep, options=OPTIONS, replace=True)
    try:
        w = locotest.World("scratch-fails-on-step")
        w.add_character("instant", controller="normal")
        with pytest.raises(EngineFailure, match="scratch failure at t = 0.01"):
            w.step(100)
        # the world stops at the failure and stays unusable, as after a C++ engine's failure
        with pytest.raises(RuntimeError, match="unusable"):
            w.step(1)
    finally:
        locotest.unregister_engine("scratch-fails-on-step")


def test_an_object_lacking_a_method_is_rejected_when_the_world_is_made():
    class Incomplete:
        def __init__(self, options):
            self.inner = MujocoPythonEngine(options)

        def __getattr__(self, name):
            if name == "contacts":
                raise AttributeError(name)
            return getattr(self.inner, name)

    locotest.register_engine("scratch-incomplete", Incomplete, options=OPTIONS, replace=True)
    try:
        with pytest.raises(ValueError, match="scratch-incomplete.*no method 'contacts'"):
            locotest.World("scratch-incomplete")
    finally:
        locotest.unregister_engine("scratch-incomplete")


@pytest.mark.skipif(not HAVE_CPP_MUJOCO, reason="compares with the C++ mujoco adapter's messages")
@pytest.mark.parametrize("options", [dict(iterations=0), dict(iterations=2.5), dict(solver="bogus"),
                                     dict(cone=1), dict(tolerance=float("nan")), dict(contact_mass=1e6),
                                     dict(gravity="x"), dict(itertions=3)])
def test_options_are_validated_like_a_cpp_engines(options):
    with pytest.raises(ValueError) as ours:
        locotest.World(NAME, **options)
    with pytest.raises(ValueError) as cpp:
        locotest.World("mujoco", **options)
    key = next(iter(options))
    assert f"'{key}'" in str(ours.value) and f"'{NAME}'" in str(ours.value)
    if key in {o["name"] for o in OPTIONS}:
        # the same declaration gives the same message, engine name aside
        assert str(ours.value).replace(f"'{NAME}'", "'mujoco'") == str(cpp.value)


def test_options_take_effect():
    made.clear()
    w = locotest.World(PROBE, integrator="implicitfast", solver="cg", cone="elliptic", iterations=7,
                       tolerance=1e-8, gravity=-3.0, contact_mass=10.0)
    w.add_character("instant")
    m = made[-1].m
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and m.opt.solver == mujoco.mjtSolver.mjSOL_CG
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.iterations == 7 and m.opt.tolerance == 1e-8 and tuple(m.opt.gravity) == (0.0, -3.0, 0.0)
    solref_10 = m.geom_solref[1:].copy()
    locotest.World(PROBE).add_character("instant")
    solref_5 = made[-1].m.geom_solref[1:]
    # ODE's contact spring per unit effective mass: twice the mass, half the damping rate, twice the time
    # constant (unless clamped at two steps)
    assert np.all(solref_10[:, 0] >= solref_5[:, 0]) and np.any(solref_10[:, 0] > solref_5[:, 0])
    assert w.options["iterations"] == 7


# -- the conformance suite's torque-sign check ----------------------------------------------------------

# the suite's own check (tests/conformance/test_joints.py), on this engine and on its wrong-sign twin
TORQUE_SIGN = test_joints.test_a_joint_torque_turns_the_parent_about_plus_tau_and_the_child_about_minus_tau


@pytest.mark.parametrize("joint,tau", [("lHip", (3.0, 1.0, -2.0)), ("lKnee", (-5.0, 0, 0)), ("lAnkle", (0, 0, 4.0))])
def test_the_suite_torque_sign_check_passes_here_and_fails_for_the_wrong_sign(joint, tau):
    TORQUE_SIGN(NAME, joint, tau)
    with pytest.raises(AssertionError, match="the child side got"):
        TORQUE_SIGN(WRONG_SIGN, joint, tau)


# -- the implicit joint drive (pd="engine") ----------------------------------------------------------------

class RecordsDrives(MujocoPythonEngine):
    """A scratch engine with set_joint_drives: it keeps what it was handed (and applies nothing)."""

    drives = []

    def joint_drive(self):
        return "the scratch engine's recorder"

    def set_joint_drives(self, character, drives):
        RecordsDrives.drives.append((character, np.array(drives)))


def test_a_python_engine_without_set_joint_drives_refuses_the_engine_hold():
    w = locotest.World(NAME)
    c = w.add_character("instant", start="identity")
    assert w.joint_drive == ""
    with pytest.raises(ValueError, match=r"Python engine 'mujoco-python' has no implicit joint drive.*set_joint_drives"):
        w.hold_pose(c, pd="engine")


def test_a_python_engine_with_set_joint_drives_gets_the_hold_each_step():
    name = "scratch-records-drives"
    register_mujoco_python(name, replace=True, engine_class=RecordsDrives)
    try:
        RecordsDrives.drives.clear()
        w = locotest.World(name)
        c = w.add_character("instant", start="identity")
        assert w.joint_drive == "the scratch engine's recorder"
        w.hold_pose(c, frequency=30.0, pd="engine")
        w.step(3)
        assert len(RecordsDrives.drives) == 3
        character, d = RecordsDrives.drives[-1]
        assert character == c and d.shape == (len(w.joint_names(c)), 17)
        assert np.all(d[:, 0] == 1) and np.all(d[:, 1:5] == [1, 0, 0, 0]) and np.all(d[:, 5:8] == 0)
        assert np.all(d[:, 8:14] > 0) and np.all(np.isinf(d[:, 14:17]))  # kp, kd; no torque limit
    finally:
        locotest.unregister_engine(name)
