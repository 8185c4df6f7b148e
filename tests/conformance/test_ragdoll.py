"""The unactuated character: it falls, the joints' stops hold, energy never grows, it comes to rest."""
import numpy as np
import pytest

import locotest
from helpers import mechanical_energy
from tolerances import expect_failure, tol

DT = 0.0005
FALL_SECONDS = 2.0    # on the ground by then in every engine
REST_SECONDS = 1.0    # instant at rest by tol("ragdoll_settle_by") and staying there this long
# hinge and universal stops are hard (ERP 0.2, CFM 1e-10); the ball-joint stops are soft (CFM 0.1) as in the
# original, so a falling body may push them further
LIMIT_PAST = {"hinge": 0.05, "universal": 0.05, "ball": 0.2}


def _stop_energy(w, c, limits, ball, k):
    a = w.joint_angles(c)
    d = np.maximum(0.0, np.maximum(a - limits[:, :, 1], limits[:, :, 0] - a))[ball]
    return 0.5 * k * float(np.sum(d * d))


def _drop(engine, character, seconds):
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character(character, start="identity")
    limits, types = w.joint_limits(c), w.joint_types(c)
    ball = np.array([t == "ball" for t in types])
    stop_k = 0.2 / (DT * 0.1)  # the ball-joint stops' spring, ERP / (dt CFM)
    r = w.root_body(c)
    frames = []
    while w.time < seconds - 1e-9:
        falling = w.time < FALL_SECONDS
        w.step(10 if falling else 50)
        e = mechanical_energy(w, c)
        f = dict(t=w.time, low=w.lowest_points(c).min(), root=w.body_positions(c)[r].copy(),
                 ke=e - float(np.sum(w.body_masses(c) * 9.8 * w.body_positions(c)[:, 1])),
                 angles=w.joint_angles(c).copy(), support=float(w.contacts(c)["force"][:, 1].sum()))
        if falling:
            f["energy"] = e + _stop_energy(w, c, limits, ball, stop_k)
        frames.append(f)
    return w, c, frames


@pytest.fixture(scope="module")
def drops():
    cache = {}

    def get(engine, character):
        if (engine, character) not in cache:
            # instant's drop is long enough to come to rest; bipv3's only falls
            seconds = tol("ragdoll_settle_by", engine) + REST_SECONDS if character == "instant" else FALL_SECONDS
            cache[engine, character] = _drop(engine, character, seconds)
        return cache[engine, character]
    return get


def test_ragdoll_falls_and_energy_never_grows(drops, engine, character, request):
    expect_failure(request, "ragdoll_energy", engine, character)
    w, c, frames = drops(engine, character)
    assert all(np.all(np.isfinite(f["root"])) for f in frames)
    assert w.fallen(c)
    lowest = min(f["low"] for f in frames)
    assert lowest > -0.01, f"a body went {lowest * 100:.2f} cm below the ground"
    # mechanical energy plus the elastic energy stored in the soft ball-joint stops
    e = np.array([f["energy"] for f in frames if "energy" in f])
    released = e[0] - e.min()
    rise = np.max(e - np.minimum.accumulate(e))
    assert released > 300.0
    assert rise < 0.015 * released, f"energy rose by {rise:.2f} J (the fall released {released:.1f} J)"


def test_ragdoll_joint_stops_hold_while_falling(drops, engine, character, request):
    expect_failure(request, "ragdoll_stops", engine, character)
    w, c, frames = drops(engine, character)
    limits, types = w.joint_limits(c), w.joint_types(c)
    n_coords = {"hinge": 1, "universal": 2, "ball": 3}
    worst = {}
    for f in frames:
        if f["t"] > FALL_SECONDS:
            break
        past = np.maximum(f["angles"] - limits[:, :, 1], limits[:, :, 0] - f["angles"])
        for j, t in enumerate(types):
            worst[t] = max(worst.get(t, -np.inf), float(past[j, :n_coords[t]].max()))
    for t, v in worst.items():
        assert v < LIMIT_PAST[t], f"{t} joints went {v:.3f} rad past their stops"


def test_ragdoll_comes_to_rest_on_the_ground_and_stays(drops, engine, request):
    expect_failure(request, "ragdoll_rest", engine)
    w, c, frames = drops(engine, "instant")
    root = np.array([f["root"] for f in frames])
    assert root[-1, 1] < 0.4, f"root still at {root[-1, 1]:.3f} m"
    ke = np.array([f["ke"] for f in frames])
    t = np.array([f["t"] for f in frames])
    moving = np.nonzero(ke >= tol("ragdoll_rest_ke", engine))[0]
    rest_from = t[moving[-1] + 1] if len(moving) else t[0]
    assert rest_from <= tol("ragdoll_settle_by", engine), \
        f"still moving at {t[moving[-1]]:.2f} s (kinetic energy {ke[moving[-1]]:.2f} J)"
    window = t >= rest_from
    drift = np.abs(root[window] - root[window][0]).max()
    assert drift < 0.01, f"the root moved {drift:.4f} m while lying on the ground"
    # a limb still swings a little on its free shoulder: the ground carries the weight on average
    weight = 9.8 * w.body_masses(c).sum()
    carried = np.mean([f["support"] for f, at_rest in zip(frames, window) if at_rest]) / weight
    assert carried == pytest.approx(1, abs=tol("weight_carried", engine)), f"the ground carries {carried:.3f} mg"
    assert np.abs(w.contacts(c)["point"][:, 1]).max() < tol("contact_height", engine)
