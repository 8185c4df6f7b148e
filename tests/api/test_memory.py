"""Memory per character stays bounded (allocated, virtual and resident), so large sweeps and crowds fit;
MuJoCo's arena holds what a crowd of fallen characters needs."""
import pytest

import locotest
from locotest import bench


# PhysX 5.3.1 as the sapien wheel builds it: every scene (one per character here) reserves blocks whose sizes
# are compiled in (4,096 contact-pair records, 360 KB; two island graphs in blocks of 4,096 entries, 539 KB;
# 306 KB of scene core), so a character in a world of its own costs 1.5 MB at least (measured: 1,499,389
# bytes on physx, 1,606,299 on physx-articulation); docs/engines.md#physx has the breakdown
_OVER = {"physx": "PhysX's per-scene blocks are compiled into the wheel: 1.50 MB per character (measured)",
         "physx-articulation": "as physx: 1.61 MB per character (measured)",
         "drake": "a drake world is a MultibodyPlant, a SceneGraph and their diagram and context, built in Python: "
                  "1.74 MB per character (measured)"}
# drake builds its plant anew for every character added to a shared world, and the plants it drops stay allocated
# (pydrake's keep-alive references): 35 MB per character in a shared world of twenty (measured)
_CROWD_OVER = {"drake": "the plant built anew per character added: 35 MB per character in a shared world (measured)"}


@pytest.mark.parametrize("engine", [pytest.param(e, marks=pytest.mark.xfail(reason=_OVER[e], strict=True))
                                    if e in _OVER else e for e in locotest.engines()])
def test_a_character_allocates_at_most_one_megabyte(engine):
    # twenty walking bipv3 in worlds of their own, in a fresh process; allocated counts every block handed out
    m = bench.memory_per_character(engine, "bipv3", n=20)
    for field in ("heap_per_character", "virtual_per_character", "rss_per_character"):
        if field in m:
            assert m[field] <= 1_000_000, f"{engine}: {field} {m[field]:,.0f} bytes"


@pytest.mark.parametrize("engine", [pytest.param(e, marks=pytest.mark.xfail(reason=_CROWD_OVER[e], strict=True))
                                    if e in _CROWD_OVER else e for e in locotest.engines()])
def test_a_character_in_a_crowd_of_one_world_allocates_at_most_one_megabyte(engine):
    # twenty walking bipv3 in one engine world (shared_world=True): the blocks each adds there, PhysX's included
    # (measured after the worlds of their own are freed, so resident size reuses their pages: the allocator's
    # count is the one that holds)
    m = bench.memory_per_character(engine, "bipv3", n=20)
    if "shared_heap_per_character" not in m:
        pytest.skip("this C library does not report the bytes in use")
    assert 0 < m["shared_heap_per_character"] <= 1_000_000, f"{engine}: {m['shared_heap_per_character']:,.0f} bytes"


@pytest.mark.skipif("mujoco" not in locotest.engines(), reason="mujoco not built")
@pytest.mark.parametrize("solver", ["newton", "pgs"])
def test_mujoco_arena_holds_fallen_characters_in_one_world(solver):
    # ragdolls lying on the ground give the most contacts and constraint rows; a shared world has the most dofs
    w = locotest.World("mujoco", shared_world=True, solver=solver)
    for i in range(24):
        w.add_character("instant", controller="normal" if i % 3 == 0 else None, offset=(3.0 * i, 0.0, 0.0))
    w.run(2.0)
    assert sum(w.fallen(c) for c in range(24)) >= 16
