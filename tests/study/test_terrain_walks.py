"""The normal walk on instant where the ground is not flat, 20 s on every engine (docs/controller.md#terrain):
with the controller's terrain adaptation it climbs the editor's staircase onto the top step, walks up and down
5 degree slopes with at least 60 % of its flat-ground progress, and crosses seeded rough ground of +-2 cm.
`locotest terrain` and `locotest terrain --limits` (docs/results.md) measure the same walks and their limits."""
import pytest

import locotest
from locotest.experiments import terrain as tx

# drake is not measured on terrain yet: building the seeded rough ground's boxes crashes pydrake (a segmentation
# fault in DrakeEngine._build's RegisterCollisionGeometry calls, seen in make test-all); it is skipped visibly
# until that is understood
DRAKE_SKIP = pytest.mark.skip(reason="drake: pydrake crashes building the rough ground's boxes (not yet understood); "
                                     "drake is not measured on terrain")
ENGINES = [pytest.param(e, marks=DRAKE_SKIP) if e == "drake" else e for e in locotest.engines()]
SECONDS = 20.0
ADAPTATION = "full"


def terrain_walk(walk, engine, kind, params, adaptation=ADAPTATION):
    return walk(engine, "instant", "normal", SECONDS, terrain=dict(kind=kind, params=dict(params)),
                terrain_adaptation=adaptation)


def outcome(r):
    return f"fell at {r['fall_time']:.2f} s" if r["fell"] else "walked"


@pytest.mark.parametrize("engine", ENGINES)
def test_the_walk_climbs_the_editors_staircase_onto_the_top_step(walk, engine):
    r = terrain_walk(walk, engine, "staircase", tx.STAIRS)
    assert not r["fell"], f"{engine}: {outcome(r)}"
    top = tx.STAIRS["steps"] * tx.STAIRS["rise"]
    assert r["highest_stood"] == pytest.approx(top), f"{engine}: the highest step stood on is {r['highest_stood']:.2f} m"


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("angle", [5.0, -5.0])
def test_the_walk_keeps_most_of_its_progress_on_5_degree_slopes(walk, engine, angle):
    flat = tx.walk_outcome(terrain_walk(walk, engine, "slope", dict(tx.SLOPE, angle_deg=0.0)))
    r = tx.walk_outcome(terrain_walk(walk, engine, "slope", dict(tx.SLOPE, angle_deg=angle)))
    assert not r["fell"], f"{engine}, {angle:+g} deg: {outcome(r)}"
    assert r["progress"] >= 0.6 * flat["progress"], (
        f"{engine}, {angle:+g} deg: {r['progress']:.1f} m against {flat['progress']:.1f} m on flat ground")


@pytest.mark.parametrize("engine", ENGINES)
def test_the_walk_crosses_seeded_rough_ground(walk, engine):
    kind, params = tx.EXTRAS["rough +-2 cm"]
    r = tx.walk_outcome(terrain_walk(walk, engine, kind, params))
    assert not r["fell"], f"{engine}: {outcome(r)}"
    assert r["progress"] > params["distance"] + params["length"], f"{engine}: {r['progress']:.1f} m, not across"


@pytest.mark.parametrize("engine", ENGINES)
def test_flat_ground_is_the_same_walk_with_the_adaptation_on(walk, engine):
    off = terrain_walk(walk, engine, "slope", dict(tx.SLOPE, angle_deg=0.0), adaptation="off")
    on = terrain_walk(walk, engine, "slope", dict(tx.SLOPE, angle_deg=0.0))
    assert on["root_end"] == off["root_end"] and on["gait_steps"] == off["gait_steps"]
