"""Terrain on every engine: static boxes, inclined planes and a lowered ground carry a body like the ground
does, their contacts are reported as ground contacts, and a body other than the feet touching them is a fall.

Runs on every built-in engine and on the two kinds registered at run time: the example C++ plugin
(ode-plugin) and the engine written in Python (mujoco-python)."""
import math

import numpy as np
import pytest

import locotest
from locotest import terrain as T
from locotest.registry import example_plugin_path
from scenes import box_character
from tolerances import tol

DT = 0.0005
G = 9.8
PLUGIN, PYTHON = "ode-plugin", "mujoco-python"


def _extra_engines():
    out = []
    if example_plugin_path() is not None:
        out.append(PLUGIN)
    try:
        import mujoco  # noqa: F401
        out.append(PYTHON)
    except ImportError:
        pass
    return out


TERRAIN_ENGINES = locotest.engines() + [e for e in _extra_engines() if e not in locotest.engines()]


@pytest.fixture(params=TERRAIN_ENGINES)
def t_engine(request):
    name = request.param
    registered = False
    if name not in locotest.engines():
        if name == PLUGIN:
            locotest.load_engine_plugin(example_plugin_path())  # stays loaded: a plugin cannot be unloaded
        else:
            from helpers import mujoco_python
            mujoco_python().register_mujoco_python(PYTHON)
            registered = True
    yield name
    if registered:
        locotest.unregister_engine(name)


def _settle_box(engine, tmp_path, terrain, position, orientation=(1.0, 0.0, 0.0, 0.0), seconds=1.0):
    """The one-body box character (a foot of instant) set at `position` above `terrain`, stepped `seconds`."""
    w = locotest.World(engine=engine, dt=DT, terrain=terrain)
    # added clear of everything (a tilted start may not pass the overlap check), then set where it belongs
    c = w.add_character(box_character(tmp_path), position=(position[0], position[1] + 0.5, position[2]))
    s = w.body_states(c).copy()
    s[0, 0:3] = position
    s[0, 3:7] = orientation
    w.set_state(c, s)
    w.step(int(round(seconds / DT)))
    return w, c


def _mean_force(w, c, steps=200):
    """The terrain's force on the box, summed over its contacts and averaged over `steps` more steps (MuJoCo's
    soft contacts let a resting box bob by a few per cent of its weight from one step to the next)."""
    total = np.zeros(3)
    for _ in range(steps):
        w.step(1)
        total += w.contacts(c)["force"].sum(axis=0)
    return total / steps


def _half(w, c):
    return float(w.character_shapes(c)[0][0]["size"][1]) / 2


def test_a_box_dropped_on_a_terrain_box_rests_on_its_top(t_engine, tmp_path):
    top = 0.3
    block = T.box(size=(1.0, top + 0.2, 1.0), position=(0.0, top / 2 - 0.1, 1.5))
    w, c = _settle_box(t_engine, tmp_path, block, position=(0.0, top + 0.05, 1.5))
    half = _half(w, c)
    y = float(w.body_positions(c)[0, 1])
    assert y == pytest.approx(top + half, abs=tol("terrain_rest_height", t_engine)), (
        f"{t_engine}: the box rests at {y:.4f} m, the block's top + half its height is {top + half:.4f} m")
    ct = w.contacts(c)
    assert len(ct["body"]) > 0, f"{t_engine}: no contact reported on the terrain box"
    assert np.allclose(ct["point"][:, 1], top, atol=tol("contact_height", t_engine) + 1e-3)
    mg = float(w.body_masses(c)[0]) * G
    assert _mean_force(w, c)[1] / mg == pytest.approx(1, abs=tol("weight_carried", t_engine))


def test_a_box_rests_on_the_second_step_of_a_staircase(t_engine, tmp_path):
    stairs = T.staircase(steps=3, rise=0.12, run=0.4, distance=2.0, width=1.0)
    # the middle of the second step: 2.0 + 0.4 + 0.2 along +z, 0.24 m high
    w, c = _settle_box(t_engine, tmp_path, stairs, position=(0.0, 0.24 + 0.04, 2.6))
    y = float(w.body_positions(c)[0, 1])
    assert y == pytest.approx(0.24 + _half(w, c), abs=tol("terrain_rest_height", t_engine)), (
        f"{t_engine}: the box rests at {y:.4f} m on the second step")
    assert w.terrain_height(0.0, 2.6) == pytest.approx(0.24)


@pytest.mark.parametrize("piece, z", [
    (T.rough(height=0.02, seed=3, distance=1.0, length=2.0, width=1.2, cell=0.4), 2.4),
    (T.single_step(rise=0.1, distance=2.0, length=1.0), 2.5),
    (T.stepping_stones(count=3, size=0.4, gap=0.15, depth=0.3, distance=2.0), 2.35),
], ids=["rough", "single_step", "stepping_stones"])
def test_a_box_rests_on_the_new_pieces_where_their_height_says(t_engine, tmp_path, piece, z):
    # the middle of a rough cell, the top of the single step, the first stepping stone
    top = piece.height_at(0.0, z)
    w, c = _settle_box(t_engine, tmp_path, piece, position=(0.0, top + 0.04, z), seconds=0.5)
    assert w.terrain_height(0.0, z) == pytest.approx(top)
    y = float(w.body_positions(c)[0, 1])
    assert y == pytest.approx(top + _half(w, c), abs=tol("terrain_rest_height", t_engine)), (
        f"{t_engine}: the box rests at {y:.4f} m on {piece.kind}, the top there + half its height is "
        f"{top + _half(w, c):.4f} m")
    assert len(w.contacts(c)["body"]) > 0, f"{t_engine}: no contact reported on {piece.kind}"


def test_a_box_falls_into_the_gap_between_stepping_stones(t_engine, tmp_path):
    stones = T.stepping_stones(count=2, size=0.4, gap=0.4, depth=0.3, distance=2.0)
    w, c = _settle_box(t_engine, tmp_path, stones, position=(0.0, 0.04, 2.2), seconds=1.0)
    y = float(w.body_positions(c)[0, 1])
    assert y == pytest.approx(-0.3 + _half(w, c), abs=tol("terrain_rest_height", t_engine)), (
        f"{t_engine}: the box dropped into the gap rests at {y:.4f} m, not on the pit's floor")


def test_a_box_stays_put_on_a_gentle_inclined_plane(t_engine, tmp_path):
    # 10 degrees, well inside the friction cone (mu = 0.8 > tan 10 = 0.18): the box sticks where it is set
    angle = math.radians(10.0)
    incline = T.plane(10.0, distance=1.0)
    z = 3.0
    n = np.array([0.0, math.cos(angle), -math.sin(angle)])
    surface = np.array([0.0, (z - 1.0) * math.tan(angle), z])
    q = (math.cos(-angle / 2), math.sin(-angle / 2), 0.0, 0.0)  # pitched so its sole lies on the plane
    probe = locotest.World(engine=t_engine, dt=DT)
    half = _half(probe, probe.add_character(box_character(tmp_path)))
    start = surface + (half + 0.002) * n
    w, c = _settle_box(t_engine, tmp_path, incline, position=tuple(start), orientation=q, seconds=1.0)
    moved = float(np.linalg.norm(w.body_positions(c)[0] - (surface + half * n)))
    assert moved < tol("terrain_stick", t_engine), f"{t_engine}: the box moved {moved * 1000:.1f} mm on a 10 degree plane"
    ct = w.contacts(c)
    assert len(ct["body"]) > 0
    mg = float(w.body_masses(c)[0]) * G
    # the plane carries the weight: normal and friction together balance gravity (an engine that reports no
    # friction forces: the normal force alone, mg cos 10 along the normal)
    expected = [0.0, 1.0, 0.0] if tol("reported_friction", t_engine) else math.cos(angle) * n
    assert _mean_force(w, c) / mg == pytest.approx(expected, abs=tol("weight_carried", t_engine))


def test_the_ground_of_a_slope_down_lies_below(t_engine, tmp_path):
    down = T.slope(-10.0, distance=1.0, length=2.0)
    low = 2.0 * math.tan(math.radians(-10.0))
    w, c = _settle_box(t_engine, tmp_path, down, position=(0.0, low + 0.05, 5.0))
    assert float(w.body_positions(c)[0, 1]) == pytest.approx(low + _half(w, c), abs=tol("terrain_rest_height", t_engine))
    assert w.terrain_height(0.0, 5.0) == pytest.approx(low)
    assert w.terrain_height(0.0, 0.0) == 0.0


def test_a_body_other_than_the_feet_touching_terrain_is_a_fall(t_engine):
    # a wall 1.2 m ahead: the walking character runs into it; it has fallen at the step where a body other than
    # the feet first touches the wall, before any such body reaches the ground
    wall_z = 1.2
    w = locotest.World(engine=t_engine, dt=DT, terrain=T.box(size=(4.0, 2.0, 0.4), position=(0.0, 1.0, wall_z + 0.2)))
    c = w.add_character("instant", controller="normal")
    feet = set(w.foot_bodies(c))
    first = None
    for _ in range(int(3.0 / DT) // 10):
        w.step(10)
        ct = w.contacts(c)
        others = [i for i, b in enumerate(ct["body"]) if b not in feet]
        if others:
            first = ct
            break
    assert first is not None, f"{t_engine}: the character never touched the wall"
    others = [i for i, b in enumerate(first["body"]) if b not in feet]
    assert any(first["point"][i, 2] > wall_z - 0.02 for i in others), (
        f"{t_engine}: the first non-foot contact is not on the wall: {first['point'][others]}")
    assert w.fallen(c), f"{t_engine}: a body other than the feet touches the wall, yet the character has not fallen"


def test_the_controller_walks_on_a_terrain_box_reading_its_forces_per_foot(t_engine):
    # the start plateau of a slope down is a terrain box under the character, not the ground plane: the walk's
    # ground reaction forces per foot come from it, carry the weight, and drive the stance changes as on the ground
    w = locotest.World(engine=t_engine, dt=DT, terrain=T.slope(-5.0, distance=6.0))
    c = w.add_character("instant", controller="normal")
    # every step recorded: the feet's contacts chatter, and a 100 Hz sample of this walk was off by 5 % on physx
    # and 4-10 % on physx-articulation (measured: on PhysX this walk came out otherwise on an AMD EPYC than on
    # the Intel Xeon of the first measurement, where the flat-ground walks are the same bits on both)
    hz = round(1 / DT)
    rec = w.record(c, hz=hz)
    w.run(2.0)
    assert not w.fallen(c), f"{t_engine}: fell on the plateau at {w.fall_time(c)} s"
    assert w.controller(c).cycle >= 2, f"{t_engine}: no stance change on the plateau"
    grf = rec.grf[int(0.2 * hz):]  # from 0.2 s: settled on its feet
    mg = float(np.sum(w.body_masses(c))) * G
    carried = grf[:, :, 1].sum(axis=1).mean() / mg
    assert carried == pytest.approx(1, abs=tol("weight_carried", t_engine)), f"{t_engine}: the feet carry {carried:.3f} mg"
    assert (grf[:, 0, 1] > 0).any() and (grf[:, 1, 1] > 0).any(), f"{t_engine}: a foot never carried weight"
    assert w.terrain_height(*w.body_positions(c)[w.root_body(c), [0, 2]]) == 0.0  # still on the plateau
