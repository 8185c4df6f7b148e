"""The Bullet adapter: ODE's joint semantics and contact set-up on Bullet, and the styles walk on it."""
import math

import numpy as np
import pytest

import locotest

pytestmark = pytest.mark.skipif("bullet" not in locotest.engines(), reason="this build has no bullet adapter")

STYLES = ["inplace", "normal", "happy", "sneak", "chicken", "drunken", "jump", "snake", "wire"]
HAVE_ODE = "ode" in locotest.engines()
DT = 0.0005
DEFAULTS = {
    "gravity": -9.8, "iterations": 50, "erp": 0.2, "cfm": 0.0, "contact_erp": -1.0, "contact_cfm": -1.0,
    "friction": -1.0, "restitution": -1.0, "bounce_velocity": 1e-5, "linear_slop": 0.001,
    "split_impulse": False, "warmstarting_factor": 0.85, "two_friction_directions": True,
    "ball_stop_erp": -1.0, "ball_stop_cfm": -1.0, "gyroscopic": "explicit", "plane_contact_points": 4,
}


# -- the engine and its options ---------------------------------------------------------------------------

def test_engine_info():
    info = locotest.World(engine="bullet").engine_info
    assert info == {"name": "bullet", "library": "Bullet 3.24", "solver": "btSequentialImpulseConstraintSolver",
                    "precision": "double"}


def test_options_report_every_default():
    assert locotest.World(engine="bullet").options == DEFAULTS


def test_options_are_applied_and_reported():
    o = locotest.World(engine="bullet", iterations=20, split_impulse=True, gyroscopic="none", friction=1.0).options
    assert o["iterations"] == 20 and o["split_impulse"] is True and o["gyroscopic"] == "none"
    assert o["friction"] == 1.0 and o["erp"] == 0.2


@pytest.mark.parametrize("key,value,match", [
    ("iterations", 2.5, "option 'iterations' expects an integer"),
    ("iterations", 0, "option 'iterations' expects an integer in 1..100000"),
    ("split_impulse", 1, "option 'split_impulse' expects a bool"),
    ("gyroscopic", "sometimes", "option 'gyroscopic' got 'sometimes'"),
    ("gyroscopic", 3, "option 'gyroscopic' expects one of"),
    ("erp", "high", "option 'erp' expects a number"),
    ("erp", 0.0, "option 'erp' expects a value in"),
    ("cfm", -1.0, "option 'cfm' expects a value >= 0"),
    ("gravity", math.nan, "option 'gravity' expects a finite number"),
    ("plane_contact_points", 0, "option 'plane_contact_points' expects an integer in 1..16"),
])
def test_bad_option_values_are_named(key, value, match):
    with pytest.raises(ValueError, match=match):
        locotest.World(engine="bullet", **{key: value})


# -- joints: the zero pose, the reachable rotations and the stops are ODE's ---------------------------------

@pytest.mark.parametrize("character", ["bipv3", "instant"])
def test_identity_pose_holds_without_gravity(character):
    # no force, no motion: every stop is clear of the zero pose (a 100 rad "no stop" must not wrap)
    w = locotest.World(engine="bullet", gravity=0.0)
    c = w.add_character(character, position=(0, 2.0, 0), start="identity")
    w.step(2000)
    assert np.abs(w.joint_angles(c)).max() < 1e-9
    assert np.abs(w.body_angular_velocities(c)).max() < 1e-9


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
    return w.joint_angles(c)[j], w.joint_limits(c)[j]


@pytest.mark.parametrize("joint,axis,expected", [
    ("lKnee", (1, 0, 0), (2.5, 0, 0)),
    ("lKnee", (-1, 0, 0), (0.0, 0, 0)),
    ("rElbow", (0, 1, 0), (-2.7, 0, 0)),       # the elbow axis is -y
    # Q1: a torque about the foot's z ends with the foot turned about both ankle axes, as in ODE
    ("lAnkle", (0, 0, 1), (-0.75, 0.75, 0)),
    ("lAnkle", (0, 0, -1), (-0.75, 0.75, 0)),
])
def test_hard_stops_end_where_ode_ends(joint, axis, expected):
    a, _ = _driven("bullet", joint, axis)
    assert np.allclose(a, expected, atol=2e-3), f"{joint}: {a}"


@pytest.mark.parametrize("axis,coord,side,planar", [((1, 0, 0), 0, 1, True), ((-1, 0, 0), 0, 0, True),
                                                    ((0, 0, -1), 2, 0, False), ((0, 1, 0), 1, 0, False)])
def test_ball_joint_stops_are_soft_springs_as_in_ode(axis, coord, side, planar):
    # 40 N m on a stop of k = erp / (dt cfm) = 4000 N m / rad: about 1 cm of overshoot
    a, lim = _driven("bullet", "lHip", axis)
    over = a[coord] - lim[coord, 1] if side == 1 else lim[coord, 0] - a[coord]
    assert 0.004 < over < 0.02, f"lHip coordinate {coord}: {a[coord]:.4f} against the stop {lim[coord, side]}"
    # in a plane the pose at the stop is the same in both engines, so is the overshoot
    if HAVE_ODE and planar:
        ref, _ = _driven("ode", "lHip", axis)
        ref_over = ref[coord] - lim[coord, 1] if side == 1 else lim[coord, 0] - ref[coord]
        assert over == pytest.approx(ref_over, abs=4e-3)


def test_joint_torque_signs_match_ode():
    # one step from rest: +tau on the parent, -tau on the child, so the child turns about -tau
    w = locotest.World(engine="bullet", gravity=0.0)
    c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    tau = np.zeros((len(names), 3))
    tau[names.index("lKnee")] = (-5.0, 0, 0)
    w.set_joint_torques(c, tau)
    w.step(20)
    assert w.joint_angles(c)[names.index("lKnee"), 0] > 1e-4


# -- contacts -----------------------------------------------------------------------------------------------

def test_no_contact_before_touching_and_feet_only_while_walking():
    w = locotest.World(engine="bullet")
    c = w.add_character("instant", controller="normal")
    w.step(1)  # the soles start 7 mm above the ground
    assert len(w.contacts(c)["body"]) == 0
    feet = set(w.foot_bodies(c))
    total = []
    for _ in range(400):
        w.step(10)
        ct = w.contacts(c)
        assert set(ct["body"].tolist()) <= feet
        assert np.all(np.abs(ct["point"][:, 1]) < 0.01)
        total.append(ct["force"].sum(axis=0) if len(ct["body"]) else np.zeros(3))
    # the ground carries the weight on average
    mg = float(np.sum(w.body_masses(c))) * 9.8
    assert np.mean(np.array(total)[100:, 1]) == pytest.approx(mg, rel=0.05)


def test_contact_forces_respect_the_friction_pyramid():
    # each tangent direction within mu N (two fixed directions, x and z for a flat ground, as ODE's pyramid).
    # A point whose normal impulse fell back to zero during the solver's sweeps keeps the friction it had:
    # Bullet's PGS then skips its friction rows instead of clearing them. We report what was applied; it is
    # small next to the weight.
    # small next to the weight (measured: 0.6 % of it on average, 14 % at most, over a 20 s walk).
    w = locotest.World(engine="bullet")
    c = w.add_character("instant", controller="normal")
    mg = float(np.sum(w.body_masses(c))) * 9.8
    loose = []
    for _ in range(400):
        w.step(10)
        f = w.contacts(c)["force"]
        if len(f):
            assert np.all(f[:, 1] >= -1e-6)
            pressed = f[:, 1] > 0
            bound = 0.8 * f[pressed, 1] * (1 + 1e-9) + 1e-6
            assert np.all(np.abs(f[pressed, 0]) <= bound) and np.all(np.abs(f[pressed, 2]) <= bound)
            loose.append(np.abs(f[~pressed][:, [0, 2]]).sum() / mg)
    assert max(loose) < 0.2 and np.mean(loose) < 0.02


# the nine styles on this engine are tested with every other engine in tests/test_walking.py
