"""The unactuated character on each engine: it falls, settles, stays; limits hold; PD holds a pose."""
import numpy as np
import pytest

import locotest
from helpers import mechanical_energy

DT = 0.0005


FALL_SECONDS = 2.0    # the figure is on the ground by then in every engine
SETTLE_BY = 10.0      # it must be at rest by this time ...
REST_SECONDS = 5.0    # ... and stay there this long
# the ball-joint stops are soft springs (CFM 0.1, ERP 0.2): k = ERP / (dt CFM) N m / rad beyond a stop
STOP_K = 0.2 / (DT * 0.1)


def stop_energy(w, c, limits, ball):
    a = w.joint_angles(c)
    d = np.maximum(0.0, np.maximum(a - limits[:, :, 1], limits[:, :, 0] - a))[ball]
    return 0.5 * STOP_K * float(np.sum(d * d))


def kinetic_energy(w, c):
    return mechanical_energy(w, c) - float(np.sum(w.body_masses(c) * 9.8 * w.body_positions(c)[:, 1]))


def drop(engine, character, every=10):
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character(character, start="identity")
    limits, types = w.joint_limits(c), w.joint_types(c)
    ball = np.array([t == "ball" for t in types])
    frames = []
    n = int(round((SETTLE_BY + REST_SECONDS) / DT / every))
    for _ in range(n):
        w.step(every)
        f = dict(t=w.time, low=w.lowest_points(c).min(), root=w.body_positions(c)[0].copy(),
                 ke=kinetic_energy(w, c), angles=w.joint_angles(c).copy())
        if w.time <= FALL_SECONDS:
            f["energy"] = mechanical_energy(w, c) + stop_energy(w, c, limits, ball)
        frames.append(f)
    return w, c, frames


@pytest.fixture(scope="module")
def drops():
    cache = {}

    def get(engine, character):
        if (engine, character) not in cache:
            cache[engine, character] = drop(engine, character)
        return cache[engine, character]
    return get


# at rest: the kinetic energy left is that of a limb swinging freely on an undamped joint (the shoulders
# have no stops), far below a joule
REST_KE = 0.5


@pytest.mark.slow  # the drops: every engine and character falls and settles for seconds
def test_ragdoll_falls_comes_to_rest_and_stays(drops, engine, character):
    w, c, frames = drops(engine, character)
    root = np.array([f["root"] for f in frames])
    assert np.all(np.isfinite(root))
    assert w.fallen(c)
    assert root[-1, 1] < 0.4, f"root still at {root[-1, 1]:.3f} m"
    lowest = min(f["low"] for f in frames)
    assert lowest > -0.01, f"a body went {lowest * 100:.2f} cm below the ground"
    ke = np.array([f["ke"] for f in frames])
    t = np.array([f["t"] for f in frames])
    moving = np.nonzero(ke >= REST_KE)[0]
    rest_from = t[moving[-1] + 1] if len(moving) else t[0]
    assert rest_from <= SETTLE_BY, f"still moving at {t[moving[-1]]:.2f} s (kinetic energy {ke[moving[-1]]:.2f} J)"
    window = (t >= rest_from) & (t <= rest_from + REST_SECONDS)
    assert t[window][-1] - t[window][0] >= REST_SECONDS - 2 * DT * 10
    drift = np.abs(root[window] - root[window][0]).max()
    assert drift < 0.01, f"the root moved {drift:.4f} m while lying on the ground"


@pytest.mark.slow
def test_ragdoll_energy_never_rises_during_the_fall(drops, engine, character):
    _, _, frames = drops(engine, character)
    # mechanical energy plus the elastic energy stored in the soft ball-joint stops
    e = np.array([f["energy"] for f in frames if "energy" in f])
    released = e[0] - e.min()
    rise = np.max(e - np.minimum.accumulate(e))
    assert released > 300.0
    assert rise < 0.015 * released, f"energy rose by {rise:.2f} J (the fall released {released:.1f} J)"


def _limit_violation(angles, limits, types):
    """Largest excursion (rad) of any joint coordinate beyond its range, per joint type."""
    worst = {}
    lo, hi = limits[:, :, 0], limits[:, :, 1]
    over = np.maximum(angles - hi, lo - angles)
    for j, t in enumerate(types):
        n = 1 if t == "hinge" else 2 if t == "universal" else 3
        worst[t] = max(worst.get(t, 0.0), float(over[j, :n].max()))
    return worst


# hinge and universal stops are hard (ERP 0.2, CFM 1e-10); the ball-joint stops are soft (CFM 0.1) as in the original
LIMIT_TOL = {"hinge": 0.05, "universal": 0.05, "ball": 0.2}


@pytest.mark.slow
def test_joint_limits_hold_while_falling(drops, engine, character):
    w, c, frames = drops(engine, character)
    limits, types = w.joint_limits(c), w.joint_types(c)
    worst = {}
    for f in frames:
        if f["t"] > FALL_SECONDS:
            break
        for t, v in _limit_violation(f["angles"], limits, types).items():
            worst[t] = max(worst.get(t, -np.inf), v)
    for t, v in worst.items():
        assert v < LIMIT_TOL[t], f"{t} joints went {v:.3f} rad past their limits"


@pytest.mark.parametrize("joint,torque_axis,coord,side", [
    ("lKnee", (1, 0, 0), 0, "hi"),      # flex the knee past 2.5 rad
    ("rElbow", (0, 1, 0), 0, "lo"),     # elbow axis is -y: +y torque on the child drives the angle down
    ("lAnkle", (0, 0, 1), 0, "hi"),
    ("lHip", (1, 0, 0), 0, "hi"),       # the thigh swings backwards past its ball-joint stop
])
def test_joint_driven_against_limit_stays_there(engine, joint, torque_axis, coord, side):
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    j = names.index(joint)
    tau = np.zeros((len(names), 3))
    # joint convention: +tau on the parent, -tau on the child, so the child turns about -tau
    tau[j] = -40.0 * np.asarray(torque_axis, float)
    w.set_joint_torques(c, tau)
    lim = w.joint_limits(c)[j, coord]
    worst = 0.0
    for _ in range(40):
        w.step(50)
        a = w.joint_angles(c)[j, coord]
        worst = max(worst, a - lim[1] if side == "hi" else lim[0] - a)
    typ = w.joint_types(c)[j]
    assert worst > -0.05, f"{joint} never reached its {side} limit (stayed {-worst:.3f} rad inside)"
    assert worst < LIMIT_TOL[typ], f"{joint} went {worst:.3f} rad past its {side} limit under a constant torque"


def test_pd_hold_converges_to_pose(engine, character):
    # without gravity the held pose is exactly the target, so convergence is measured, not the sag
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character(character, position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    w.hold_pose(c, frequency=30.0, damping_ratio=1.0)
    # knock the held figure about, then let the PD bring it back
    w.push(c, "lLowerLeg", force=(0, 0, 80), duration=0.1)
    w.push(c, "rLowerArm", force=(0, 0, -40), duration=0.1)
    w.push(c, "head", force=(30, 0, 0), duration=0.1)
    w.step(200)
    disturbed = np.abs(w.joint_angles(c)).max()
    w.step(6000)
    err = np.abs(w.joint_angles(c)).max()
    assert disturbed > 0.03, f"the pushes moved the joints only {disturbed:.4f} rad"
    assert err < 0.005, f"joint angles {err:.4f} rad from the held pose after 3 s"
    assert np.abs(w.body_angular_velocities(c)).max() < 0.05


def test_same_inputs_same_bits(engine, character):
    def run():
        w = locotest.World(engine=engine, dt=DT)
        c = w.add_character(character, start="identity")
        w.push(c, "torso", force=(30, 0, -50), duration=0.1)
        w.step(3000)
        return w.state_hash(), w.body_states(c)
    h1, s1 = run()
    h2, s2 = run()
    assert h1 == h2, f"{engine}: {h1:#x} != {h2:#x}"
    assert np.array_equal(s1, s2)


def test_reset_replays_from_the_start(engine):
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character("instant")
    s0 = w.body_states(c)
    w.step(500)
    h = w.state_hash()
    w.reset()
    assert w.time == 0.0
    assert np.array_equal(w.body_states(c), s0)
    w.step(500)
    assert w.state_hash() == h
