"""Terrain as users build it: the pieces' geometry, bad input with clear errors, the World's rules (terrain
before the first character, no overlap with the start pose, a fall height measured from the terrain), and the
flat ground unchanged by an empty terrain."""
import math

import numpy as np

import pytest

import locotest
from locotest import terrain as T


def test_a_slope_up_climbs_to_its_plateau():
    s = T.slope(10.0, distance=2.0, length=5.0)
    top = 5.0 * math.tan(math.radians(10.0))
    assert s.height_at(0.0, 1.9) == 0.0
    assert s.height_at(0.0, 4.5) == pytest.approx(2.5 * math.tan(math.radians(10.0)))
    assert s.height_at(0.0, 7.0) == pytest.approx(top)
    assert s.height_at(0.0, 30.0) == pytest.approx(top)
    assert s.height_at(10.0, 4.5) == 0.0  # beyond its 6 m width


def test_a_slope_down_starts_on_a_plateau_at_the_ground_level():
    s = T.slope(-5.0, distance=1.0, length=4.0)
    low = -4.0 * math.tan(math.radians(5.0))
    assert s.ground_height == pytest.approx(low)
    assert s.height_at(0.0, 0.0) == 0.0 and s.height_at(0.0, -9.0) == 0.0
    assert s.height_at(0.0, 3.0) == pytest.approx(-2.0 * math.tan(math.radians(5.0)))
    assert s.height_at(0.0, 8.0) == pytest.approx(low)


def test_a_slope_faces_its_heading():
    s = T.slope(10.0, heading_deg=90.0, distance=1.0)
    assert s.height_at(3.0, 0.0) == pytest.approx(2.0 * math.tan(math.radians(10.0)))
    assert s.height_at(0.0, 3.0) == 0.0


def test_a_staircase_has_its_rise_and_run():
    st = T.staircase(steps=3, rise=0.15, run=0.25, distance=3.0)
    assert [st.height_at(0.0, z) for z in (2.9, 3.1, 3.3, 3.6, 5.0)] == pytest.approx([0, 0.15, 0.30, 0.45, 0.45])
    assert len(st.boxes) == 3


def test_an_inclined_plane_meets_the_ground_at_its_distance():
    p = T.plane(20.0, distance=2.0)
    assert p.height_at(0.0, 1.0) == 0.0
    assert p.height_at(0.0, 4.0) == pytest.approx(2.0 * math.tan(math.radians(20.0)))


@pytest.mark.parametrize("make, match", [
    (lambda: T.staircase(rise=-0.1), r"rise must be a finite number in \(0, 0.5\], got -0.1"),
    (lambda: T.staircase(steps=0), r"steps must be in \[1, 50\], got 0"),
    (lambda: T.staircase(run=float("nan")), r"run must be a finite number in \[0.05, 5\], got nan"),
    (lambda: T.slope(61.0), r"angle_deg must be a finite number in \[-60, 60\], got 61.0"),
    (lambda: T.slope(-75), r"angle_deg must be a finite number in \[-60, 60\], got -75"),
    (lambda: T.slope(10.0, length=float("inf")), r"length must be a finite number in \(0, 100\], got inf"),
    (lambda: T.plane(-10.0), r"angle_deg must be a finite number in \(0, 60\], got -10.0"),
    (lambda: T.box(size=(1, 0, 1), position=(0, 0, 3)), r"size\[y\] must be a finite number in \(0, 1000\], got 0"),
    (lambda: T.box(size=(1, 1, 1), position=(0, float("nan"), 3)), r"position\[y\] must be a finite number"),
    (lambda: T.rough(height=0.0), r"height must be a finite number in \(0, 0.2\], got 0.0"),
    (lambda: T.rough(height=0.5), r"height must be a finite number in \(0, 0.2\], got 0.5"),
    (lambda: T.rough(seed=-1), r"seed must be an integer >= 0, got -1"),
    (lambda: T.rough(seed=1.5), r"seed must be an integer >= 0, got 1.5"),
    (lambda: T.rough(cell=0.01), r"cell must be a finite number in \[0.05, 5\], got 0.01"),
    (lambda: T.rough(length=100, width=20, cell=0.1), r"rough: 1000 x 200 = 200000 cells; at most 4000"),
    (lambda: T.single_step(rise=-0.1), r"rise must be a finite number in \(0, 0.5\], got -0.1"),
    (lambda: T.single_step(length=float("inf")), r"length must be a finite number in \[0.05, 100\], got inf"),
    (lambda: T.stepping_stones(count=0), r"count must be in \[1, 100\], got 0"),
    (lambda: T.stepping_stones(gap=0.0), r"gap must be a finite number in \(0, 2\], got 0.0"),
    (lambda: T.stepping_stones(depth=float("nan")), r"depth must be a finite number in \(0, 10\], got nan"),
    (lambda: T.stepping_stones(size=0.01), r"size must be a finite number in \[0.05, 5\], got 0.01"),
])
def test_bad_pieces_are_refused_naming_the_argument_value_and_range(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_rough_ground_is_seeded_and_bounded():
    r = T.rough(height=0.02, seed=7, distance=1.0, length=3.0, width=1.2, cell=0.3)
    assert r.height_at(0.0, 0.0) == 0.0 and r.height_at(0.0, -9.0) == 0.0  # the start plateau
    assert r.height_at(0.0, 4.5) == 0.0  # flat again beyond it
    assert r.ground_height == -0.02
    tops = [r.height_at(x, z) for x in np.linspace(-0.55, 0.55, 4) for z in np.arange(1.15, 4.0, 0.3)]
    assert len(r.boxes) == 2 + 10 * 4
    assert max(tops) <= 0.02 and min(tops) >= -0.02 and np.std(tops) > 0.005
    assert r == T.rough(height=0.02, seed=7, distance=1.0, length=3.0, width=1.2, cell=0.3)  # the same seed
    assert r.boxes != T.rough(height=0.02, seed=8, distance=1.0, length=3.0, width=1.2, cell=0.3).boxes


def test_a_single_step_goes_up_and_down():
    s = T.single_step(rise=0.12, distance=2.0, length=1.0)
    assert [s.height_at(0.0, z) for z in (1.9, 2.1, 2.9, 3.1)] == pytest.approx([0, 0.12, 0.12, 0])


def test_stepping_stones_lie_over_a_pit():
    st = T.stepping_stones(count=3, size=0.4, gap=0.2, depth=0.3, distance=2.0, landing=5.0)
    # plateau to 2.0, gap, stone 2.2-2.6, gap, stone 2.8-3.2, gap, stone 3.4-3.8, gap, landing from 4.0
    zs = (1.9, 2.1, 2.4, 2.7, 3.0, 3.3, 3.6, 3.9, 4.5, 9.5)
    assert [st.height_at(0.0, z) for z in zs] == pytest.approx([0, -0.3, 0, -0.3, 0, -0.3, 0, -0.3, 0, -0.3])


def test_the_new_pieces_round_trip_through_their_dict():
    pieces = [T.rough(seed=2, length=2.0), T.single_step(), T.stepping_stones(count=2)]
    back = T.Terrain.from_dict(T.Terrain(pieces).to_dict())
    assert [p.kind for p in back.pieces] == ["rough", "single_step", "stepping_stones"]
    assert back.core_args() == T.Terrain(pieces).core_args()


def test_a_non_piece_is_a_type_error():
    with pytest.raises(TypeError, match="terrain must be a locotest.terrain piece"):
        locotest.World("ode", terrain="stairs")


def test_the_core_refuses_bad_primitives():
    # what the pieces never produce, a C++ user (or a hand-made core call) still gets a clear error for
    w = locotest.World("ode")
    with pytest.raises(ValueError, match="terrain: box 0 size must lie in"):
        w._core.set_terrain(0.0, [[[0, 0, 3], [1, 0, 0, 0], [1, -1, 1]]], [])
    with pytest.raises(ValueError, match="terrain: plane 0 leans 70 degrees from level; a plane may lean at most 60"):
        n = [0.0, math.cos(math.radians(70)), -math.sin(math.radians(70))]
        w._core.set_terrain(0.0, [], [[n, [0, 0, 3]]])
    with pytest.raises(ValueError, match="terrain: ground_height must be a finite height"):
        w._core.set_terrain(float("nan"), [], [])


def test_terrain_overlapping_the_start_pose_is_refused():
    # a block under the left foot only: the character would start inside it
    w = locotest.World("ode", terrain=T.box(size=(0.3, 0.2, 0.4), position=(0.1, 0.0, 0.0)))
    with pytest.raises(ValueError, match=r"the start pose of character 'instant' overlaps the terrain: body "
                                         r"'[lr](Foot|Toes)' reaches .* m into terrain box 0"):
        w.add_character("instant", controller="normal")
    # an inclined plane rising from under the heels buries the toes
    w = locotest.World("ode", terrain=T.plane(30.0, distance=0.0))
    with pytest.raises(ValueError, match="overlaps the terrain"):
        w.add_character("instant")


def test_terrain_comes_before_the_first_character():
    w = locotest.World("ode")
    w.add_character("instant")
    with pytest.raises(ValueError, match=r"terrain must be added before the first character \(this world holds 1\)"):
        w.add_terrain(T.staircase())


def test_an_engine_without_terrain_says_so():
    class Flat(locotest.PythonEngine):
        def __init__(self, options):
            pass

    locotest.register_engine("scratch-flat-only", Flat, replace=True)
    try:
        with pytest.raises(ValueError, match="Python engine 'scratch-flat-only' cannot build terrain"):
            locotest.World("scratch-flat-only", terrain=T.staircase())
        locotest.World("scratch-flat-only")  # flat ground needs nothing of it
    finally:
        locotest.unregister_engine("scratch-flat-only")


def test_the_fall_height_counts_from_the_terrain_under_the_root():
    # held up by its root, instant hangs with its soles 7 mm above whatever is under it; whether it has fallen
    # depends on its root's height above that, not above the ground plane at y = 0
    def held(terrain, y, fall_height):
        w = locotest.World("ode", terrain=terrain)
        w.fall_height = fall_height
        c = w.add_character("instant", position=(0.0, y, 0.0))
        w.fix_root(c)
        w.step(20)
        return w.fallen(c)

    stand = 0.9730865  # the root's height above the soles' ground in the construction pose
    block = T.box(size=(2.0, 1.0, 2.0), position=(0.0, 0.5, 0.0))
    assert not held(block, 1.0 + stand, 0.35)
    assert held(block, 1.0 + stand, 1.2), "1.97 m above the ground plane, but only 0.97 m above the block"
    # the low ground of a slope down: the root is 0.48 m below y = 0, and stands as high as ever above the ground
    down = T.slope(-20.0, distance=0.5, length=4.0, width=1.0)
    low = -4.0 * math.tan(math.radians(20.0))
    w = locotest.World("ode", terrain=down)
    assert w.terrain_height(2.0, 0.0) == pytest.approx(low)
    w = locotest.World("ode", terrain=down)
    c = w.add_character("instant", position=(2.0, low + stand, 0.0))
    w.fix_root(c)
    w.step(20)
    assert w.body_positions(c)[w.root_body(c), 1] < 0.35 and not w.fallen(c)


def test_an_empty_terrain_is_the_flat_ground_bit_for_bit():
    def walk(**kw):
        w = locotest.World("ode", threads=1, **kw)
        w.add_character("instant", controller="normal")
        w.run(0.5)
        return w.state_hash()

    assert walk() == walk(terrain=[]) == walk(terrain=T.slope(0.0))


def test_reset_keeps_the_terrain():
    w = locotest.World("ode", terrain=T.staircase(distance=1.0))
    c = w.add_character("instant", controller="normal")
    w.run(0.3)
    h = w.state_hash()
    w.reset()
    w.run(0.3)
    assert w.state_hash() == h
    assert w.terrain_height(0.0, 1.1) == pytest.approx(0.1)
    assert w.fallen(c) is False


def test_the_terrain_experiment_reports_outcome_and_place():
    from locotest.experiments import Sweep
    from locotest.experiments import terrain as tx

    df = tx.terrain_outcomes(["ode"], slopes=(0.0, 10.0), step_heights=(0.0,), seconds=6.0,
                             sweep=Sweep(cache_dir=None, processes=1, progress=False))
    assert list(df["terrain"]) == ["flat", "slope +10 deg", "stairs 4 x 0.1 m / 0.3 m"]
    assert list(df["adaptation"]) == ["off"] * 3
    flat, up, stairs = (df.iloc[i] for i in range(3))
    assert flat["outcome"] == "walks" and flat["where"] == "flat ground" and flat["progress"] > 3.0
    # measured: with the original's unplanned-for height (1.5 x the ground ahead) the climb stalls 0.7 m up the
    # ramp, lifting its feet ever higher (without it, it fell 1.6 m up at 3.5 s)
    assert up["outcome"] == "stalls" and up["walks"] and "up the ramp" in up["where"]
    assert up["progress"] < 0.5 * flat["progress"]
    assert stairs["outcome"] == "falls" and stairs["where"] in ("before the stairs", "step 1 of 4")
    assert (df["wall_s"] > 0).all()
    from locotest.report import terrain as terrain_text
    assert "| ode | slope +10 deg |" in terrain_text.markdown(df)
    assert "ode: flat walks" in terrain_text.summary(df)


def test_the_terrain_command_line_has_help():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "locotest.cli", "terrain", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "usage: locotest terrain" in out.stdout


@pytest.mark.parametrize("shared", [False, True])
def test_every_character_of_a_world_stands_on_the_terrain(shared):
    # one engine world per character, or one for all: each sees the same terrain, built once per engine world
    w = locotest.World("ode", shared_world=shared, terrain=T.box(size=(6.0, 0.5, 1.0), position=(0.0, 0.25, 0.0)))
    c = [w.add_character("instant", position=(x, 0.5 + 0.9730865, 0.0)) for x in (0.0, 2.5)]
    w.run(0.5)  # ragdolls: they crumple onto the block
    for k in c:
        feet = w.foot_bodies(k)
        assert np.all(w.body_positions(k)[feet, 1] > 0.5), f"character {k} sank through the block"


def test_a_limit_walk_crosses_only_past_the_ramp_or_onto_the_top_step():
    from locotest.experiments import terrain as tx

    def result(kind, params, fell=False, progress=0.0, stood=0.0):
        cfg = dict(terrain=dict(kind=kind, params=params), params={})
        return dict(config=cfg, fell=fell, fall_time=None, diverged=False, error=None, seconds=20.0, gait_steps=30,
                    root_start=(0.0, 1.0, 0.0), root_end=(0.0, 1.0, progress), terrain_under_root=0.0,
                    highest_stood=stood, wall_seconds=1.0, physics_steps=40000)

    ramp = dict(tx.SLOPE, angle_deg=5.0)
    assert tx.crossed(result("slope", ramp, progress=6.5))
    assert not tx.crossed(result("slope", ramp, progress=5.5))           # not half-way along the ramp
    assert not tx.crossed(result("slope", ramp, fell=True, progress=12.0))
    stairs = dict(tx.STAIRS, rise=0.15)
    assert tx.crossed(result("staircase", stairs, progress=5.0, stood=0.6))
    assert not tx.crossed(result("staircase", stairs, progress=5.0, stood=0.45))
    assert tx.limit_config("ode", "slope down", 7.5)["terrain"]["params"]["angle_deg"] == -7.5
    assert tx.limit_config("ode", "stair rise", 0.2, "swing")["terrain_adaptation"] == "swing"
    with pytest.raises(ValueError, match="edge must be one of slope up, slope down, stair rise"):
        tx.limit_config("ode", "cliff", 1.0)
    with pytest.raises(ValueError, match="unknown terrain adaptation 'on'"):
        tx.terrain_limits(["ode"], adaptations=("on",))
    with pytest.raises(ValueError, match="unknown extra terrain 'moon'"):
        tx.terrain_outcomes(["ode"], extras=("moon",))


def test_the_limits_table_has_a_column_per_edge_and_adaptation():
    import pandas as pd
    from locotest.report import terrain as text

    df = pd.DataFrame([dict(engine="ode", adaptation=a, edge=e, unit=u, survived=v, first_fail=v + 1, capped=c,
                            probes=3)
                       for a, e, u, v, c in [("off", "slope up", "deg", 0.0, False), ("swing", "slope up", "deg", 12.5, False),
                                             ("swing", "stair rise", "m", 0.3, True)]])
    md = text.limits_markdown(df)
    assert md.splitlines()[0] == "| engine | slope up (deg), off | slope up (deg), swing | stair rise (m), swing |"
    assert "| ode | 0 | 12.5 | 0.3+ |" in md
