"""Contacts: a character touches the ground and, in a shared world, the other characters (never itself),
within the friction pyramid, and the ground carries its weight."""
import numpy as np
import pytest

import locotest
from scenes import box_character, description
from tolerances import tol

DT = 0.0005
G = 9.8


def _mu(name="instant", body="lFoot"):
    # the original's rule: the smaller of the body's and the ground's friction
    d = description(name)
    return min(next(b for b in d["bodies"] if b["name"] == body)["friction"], d["ground"]["friction"])


def _friction_excess(ct, mu):
    """Largest tangential force of a body, per friction direction (x, z), beyond mu times its normal force."""
    worst = 0.0
    for b in set(ct["body"].tolist()):
        f = ct["force"][ct["body"] == b].sum(axis=0)
        worst = max(worst, max(abs(f[0]), abs(f[2])) - mu * max(f[1], 0.0))
    return worst


def test_a_walk_touches_the_ground_with_the_feet_only(engine):
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character("instant", controller="normal")
    w.step(1)  # the soles start 7 mm above the ground
    assert len(w.contacts(c)["body"]) == 0
    feet = set(w.foot_bodies(c))
    mg = float(np.sum(w.body_masses(c))) * G
    mu = _mu()
    height, excess, support = 0.0, 0.0, []
    for _ in range(400):  # 2 s
        w.step(5)
        ct = w.contacts(c)
        assert set(ct["body"].tolist()) <= feet, f"{[names[b] for b in set(ct['body'].tolist()) - feet]} touched"
        if len(ct["body"]):
            assert np.all(ct["force"][:, 1] >= -1e-9), "the ground pulled a body down"
            height = max(height, np.abs(ct["point"][:, 1]).max())
            excess = max(excess, _friction_excess(ct, mu))
        support.append(ct["force"][:, 1].sum())
    assert height < tol("contact_height", engine), f"a contact point {height * 1000:.2f} mm off the ground"
    assert excess / mg < tol("friction_bound", engine), f"friction {excess / mg:.2%} of the weight beyond mu N"
    carried = np.mean(support[100:]) / mg
    assert carried == pytest.approx(1, abs=tol("weight_carried", engine)), f"the ground carries {carried:.3f} mg"


def test_a_pushed_box_slides_at_the_friction_limit(engine, tmp_path):
    # pushed with twice the friction limit, a box accelerates at F / m - mu g = mu g
    w = locotest.World(engine=engine, dt=DT)
    c = w.add_character(box_character(tmp_path))
    m = float(w.body_masses(c)[0])
    mu = _mu()
    w.step(600)  # settle
    w.push(c, 0, force=(2 * mu * m * G, 0, 0), duration=0.2)
    t, v, excess = [], [], 0.0
    for _ in range(300):
        w.step(1)
        t.append(w.time)
        v.append(w.body_linear_velocities(c)[0, 0])
        excess = max(excess, _friction_excess(w.contacts(c), mu))
    accel = np.polyfit(t[50:], v[50:], 1)[0]
    assert accel == pytest.approx(mu * G, rel=tol("sliding_deceleration", engine)), (
        f"the box accelerates at {accel:.3f} m/s^2, friction mu = {mu} gives {mu * G:.3f}")
    assert excess / (m * G) < tol("friction_bound", engine)


def test_bodies_of_one_character_pass_through_each_other(engine):
    # the left leg, swung inwards about the hip's twist axis, crosses the right one; nothing touches the right
    # leg, so it hangs still from the held pelvis
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    torques = np.zeros((len(names), 3))
    torques[names.index("lHip")] = (0, 0, 40.0)  # the thigh turns about -z: the foot goes to -x
    w.set_joint_torques(c, torques)
    bodies = w.body_names(c)
    right = [bodies.index(n) for n in ("rUpperLeg", "rLowerLeg", "rFoot", "rToes")]
    left_shin, right_shin = bodies.index("lLowerLeg"), bodies.index("rLowerLeg")
    start = w.body_positions(c)[right]
    gap0 = w.body_positions(c)[left_shin, 0] - w.body_positions(c)[right_shin, 0]
    w.step(2000)
    gap = w.body_positions(c)[left_shin, 0] - w.body_positions(c)[right_shin, 0]
    assert gap0 > 0.1 and gap < -0.1, f"the left shin went from {gap0:+.3f} to {gap:+.3f} m beside the right one"
    moved = np.abs(w.body_positions(c)[right] - start).max()
    assert moved < tol("fix_root_drift", engine), f"the right leg moved {moved * 1000:.3f} mm"
    assert len(w.contacts(c)["body"]) == 0


def _walk_together(engine, n, shared, steps=1000, apart=0.0, first=0):
    w = locotest.World(engine=engine, dt=DT, shared_world=shared, threads=1)
    # side by side along x, `apart` metres between neighbours (0: all in the same place)
    cs = [w.add_character("instant", controller="normal", offset=(apart * (first + k), 0, 0)) for k in range(n)]
    heights = []
    for _ in range(steps // 50):
        w.step(50)
        heights += [np.abs(w.contacts(c)["point"][:, 1]).max(initial=0.0) for c in cs]
    return w, cs, max(heights)


def test_characters_in_worlds_of_their_own_do_not_interact(engine):
    alone, (a,), _ = _walk_together(engine, 1, shared=False)
    w, cs, _ = _walk_together(engine, 2, shared=False)
    for c in cs:
        assert np.array_equal(w.body_states(c), alone.body_states(a)), "a character walked differently beside another"


def test_characters_apart_in_a_shared_world_walk_as_alone(engine):
    # 3 m apart they never meet: each walks as it does in a world of its own at the same place
    w, cs, height = _walk_together(engine, 2, shared=True, apart=3.0)
    assert height < tol("contact_height", engine), "a contact off the ground"
    atol = tol("shared_world_motion", engine)
    if atol is not None:
        for k, c in enumerate(cs):
            alone, (a,), _ = _walk_together(engine, 1, shared=False, apart=3.0, first=k)
            d = np.abs(w.body_positions(c) - alone.body_positions(a)).max()
            assert d < atol, f"a character sharing the world moved {d:.3g} m away from its walk alone"


def _drop_onto_another(engine, shared):
    """A ragdoll held in the identity pose, dropped from 0.3 m above another one whose root is held fixed;
    returns the world, the two, and the lowest point (m) the dropped one reached in 0.7 s (a free fall reaches
    the ground after 0.65 s) and whether it touched the ground meanwhile."""
    w = locotest.World(engine=engine, dt=DT, shared_world=shared, threads=1)
    below = w.add_character("bipv3", start="identity")
    w.fix_root(below)
    w.hold_pose(below, frequency=30)
    above = w.add_character("bipv3", start="identity", offset=(0, 2.1, 0))
    w.hold_pose(above, frequency=30)
    lowest, touched = np.inf, False
    for _ in range(28):
        w.step(50)
        lowest = min(lowest, w.lowest_points(above).min())
        touched = touched or len(w.contacts(above)["body"]) > 0
    return w, below, above, lowest, touched


def test_a_character_dropped_onto_another_in_a_shared_world_lands_on_it(engine):
    # the crowd case: characters sharing an engine world collide with each other (each still never with itself)
    w, below, above, lowest, touched = _drop_onto_another(engine, shared=True)
    assert lowest > 0.5, f"the dropped character went through the other one: its lowest point came to {lowest:.3f} m"
    assert not touched, "the dropped character reached the ground"
    # contacts() are the ground's only: the touch between the two is not reported as a ground contact
    assert len(w.contacts(below)["body"]) == 0


def test_a_character_dropped_in_a_world_of_its_own_falls_to_the_ground(engine):
    # the same drop with each character in an engine world of its own: nothing stops it
    w, below, above, lowest, touched = _drop_onto_another(engine, shared=False)
    assert lowest < 0.2
