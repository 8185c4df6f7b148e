"""Joints: the sign of a joint torque, hard and soft stops, and a PD that holds a pose."""
import numpy as np
import pytest

import locotest
from scenes import anchor, angular_momentum, description, model_character, subtree  # noqa: F401 (a fixture)
from tolerances import expect_failure, tol

DT = 0.0005


# -- torque signs: +tau on the parent, -tau on the child ---------------------------------------------------

@pytest.mark.parametrize("joint,tau", [("lHip", (3.0, 1.0, -2.0)), ("lKnee", (-5.0, 0, 0)),
                                       ("lAnkle", (0, 0, 4.0)), ("pelvis_lowerback", (0, 6.0, 0))],
                         ids=["ball", "hinge", "universal", "ball-at-the-root"])
def test_a_joint_torque_turns_the_parent_about_plus_tau_and_the_child_about_minus_tau(engine, joint, tau):
    # a free-floating figure at rest without gravity: about the joint's anchor the joint force has no moment,
    # so each side's angular momentum grows by its torque times the time (along tau: a hinge or universal joint
    # adds constraint torques, but not along its free axes)
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
    j = w.joint_names(c).index(joint)
    _, child = w.joint_parents_children(c)[j]
    torques = np.zeros((len(w.joint_names(c)), 3))
    torques[j] = tau
    w.set_joint_torques(c, torques)
    point = anchor(w, c, "instant", joint)
    n = 10
    w.step(n)
    kids = subtree(w, c, child)
    rest = set(range(len(w.body_names(c)))) - kids
    t = np.asarray(tau) / np.linalg.norm(tau)
    impulse = np.linalg.norm(tau) * n * DT
    on_child = angular_momentum(w, c, kids, point) @ t / impulse
    on_parent = angular_momentum(w, c, rest, point) @ t / impulse
    rel = tol("torque_sign", engine)
    assert on_child == pytest.approx(-1, abs=rel), f"{engine} {joint}: the child side got {on_child:+.4f} tau"
    assert on_parent == pytest.approx(1, abs=rel), f"{engine} {joint}: the parent side got {on_parent:+.4f} tau"


def test_a_joint_torque_on_a_held_figure_turns_the_child_about_minus_tau(engine):
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
    r = w.root_body(c)
    w.fix_root(c)
    names = w.joint_names(c)
    j = names.index("lKnee")
    _, child = w.joint_parents_children(c)[j]
    torques = np.zeros((len(names), 3))
    torques[j] = (-5.0, 0, 0)
    w.set_joint_torques(c, torques)
    w.step(200)
    assert w.body_angular_velocities(c)[child, 0] > 0.05
    assert w.joint_angles(c)[j, 0] > 0.05  # the knee flexes: +x is its axis
    assert np.abs(w.body_positions(c)[r] - (0, 2.0, 0)).max() < tol("fix_root_drift", engine)


# -- stops -------------------------------------------------------------------------------------------------

def test_the_identity_pose_is_clear_of_every_stop(engine, model_character):
    # no force, no motion: every stop lies clear of the zero pose (a 100 rad "no stop" must not wrap either)
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character(model_character, position=(0, 2.0, 0), start="identity")
    w.step(1000)
    assert np.abs(w.joint_angles(c)).max() < tol("identity_rest", engine)
    assert np.abs(w.body_angular_velocities(c)).max() < tol("identity_rest", engine)


def _driven(engine, character, joint, torque_axis, seconds, every=50, torque=40.0):
    """A held figure without gravity, one joint driven with a constant torque; its coordinates every `every` steps."""
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character(character, position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    j = names.index(joint)
    torques = np.zeros((len(names), 3))
    torques[j] = -torque * np.asarray(torque_axis, float)  # the child turns about +torque_axis
    w.set_joint_torques(c, torques)
    angles = []
    for _ in range(int(round(seconds / DT / every))):
        w.step(every)
        angles.append(w.joint_angles(c)[j].copy())
    return np.array(angles), w.joint_limits(c)[j], w.joint_types(c)[j]


@pytest.mark.parametrize("joint,axis,coord,side", [
    ("lKnee", (1, 0, 0), 0, "hi"),    # flex the knee past 2.5 rad
    ("rElbow", (0, 1, 0), 0, "lo"),   # the elbow axis is -y: the child turning about +y drives the angle down
    ("lAnkle", (0, 0, 1), 0, "hi"),
])
def test_hinge_and_universal_stops_are_hard(engine, joint, axis, coord, side, request):
    expect_failure(request, "hard_stop", engine, joint)
    angles, lim, typ = _driven(engine, "bipv3", joint, axis, seconds=1.0)
    assert typ in ("hinge", "universal")
    a = angles[:, coord]
    past = a - lim[coord, 1] if side == "hi" else lim[coord, 0] - a
    assert past.max() > -0.05, f"{joint} never reached its {side} stop (stayed {-past.max():.3f} rad inside)"
    assert past.max() < tol("hard_stop_transient", engine), f"{joint} went {past.max():.4f} rad past its stop"
    assert abs(past[-1]) < tol("hard_stop", engine), f"{joint} rests {past[-1]:+.5f} rad from its stop"


@pytest.mark.parametrize("axis,coord,side", [((1, 0, 0), 0, "hi"), ((0, 1, 0), 1, "lo")],
                         ids=["thigh-back", "thigh-in"])
def test_ball_joint_stops_are_soft_springs(engine, axis, coord, side):
    # the original's ball-joint stops have CFM 0.1: a spring k = ERP / (dt CFM) beyond the stop, so a constant
    # torque holds the joint tau / k past it
    spec = next(j for j in description("instant")["joints"] if j["name"] == "lHip")
    k = spec["limit_erp"] / (DT * spec["limit_cfm"])
    angles, lim, typ = _driven(engine, "instant", "lHip", axis, seconds=2.0, every=20)
    assert typ == "ball"
    a = angles[len(angles) // 2:, coord]  # the last second
    past = np.median(a - lim[coord, 1] if side == "hi" else lim[coord, 0] - a)
    expected = 40.0 / k
    assert past == pytest.approx(expected, rel=tol("soft_stop", engine)), (
        f"lHip rests {past:.4f} rad past its stop; a spring of {k:.0f} N m / rad gives {expected:.4f}")


# -- PD hold -----------------------------------------------------------------------------------------------

def test_pd_hold_brings_a_knocked_figure_back_to_its_pose(engine, character, request):
    expect_failure(request, "pd_hold", engine, character)
    # without gravity the held pose is exactly the target, so convergence is measured, not the sag
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character(character, position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    w.hold_pose(c, frequency=30.0, damping_ratio=1.0)
    w.push(c, "lLowerLeg", force=(0, 0, 80), duration=0.1)
    w.push(c, "rLowerArm", force=(0, 0, -40), duration=0.1)
    w.push(c, "head", force=(30, 0, 0), duration=0.1)
    w.step(200)
    disturbed = np.abs(w.joint_angles(c)).max()
    w.step(3000)
    err = np.abs(w.joint_angles(c)).max()
    assert disturbed > 0.03, f"the pushes moved the joints only {disturbed:.4f} rad"
    assert err < 0.005, f"joint angles {err:.4f} rad from the held pose 1.5 s after the pushes"
    assert np.abs(w.body_angular_velocities(c)).max() < 0.05
