"""Memory per character stays bounded (allocated, virtual and resident), so large sweeps and crowds fit;
MuJoCo's arena holds what a crowd of fallen characters needs."""
import pytest

import locotest
from locotest import bench


@pytest.mark.parametrize("engine", locotest.engines())
def test_a_character_allocates_at_most_one_megabyte(engine):
    # twenty walking bipv3 in worlds of their own, in a fresh process; allocated counts every block handed out
    m = bench.memory_per_character(engine, "bipv3", n=20)
    for field in ("heap_per_character", "virtual_per_character", "rss_per_character"):
        if field in m:
            assert m[field] <= 1_000_000, f"{engine}: {field} {m[field]:,.0f} bytes"


@pytest.mark.slow
@pytest.mark.skipif("mujoco" not in locotest.engines(), reason="mujoco not built")
@pytest.mark.parametrize("solver", ["newton", "pgs"])
def test_mujoco_arena_holds_fallen_characters_in_one_world(solver):
    # ragdolls lying on the ground give the most contacts and constraint rows; a shared world has the most dofs
    w = locotest.World("mujoco", shared_world=True, solver=solver)
    for i in range(24):
        w.add_character("instant", controller="normal" if i % 3 == 0 else None, offset=(3.0 * i, 0.0, 0.0))
    w.run(2.0)
    assert sum(w.fallen(c) for c in range(24)) >= 16
