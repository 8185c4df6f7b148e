"""What only the PhysX adapters promise: the broad phase, which the scene is made with to keep the heap out of
the step, changes no bit of the motion. Every engine-generic check (model, torque signs, stops, contacts,
set_state, options by their effect, allocations) is in tests/conformance/ and tests/api/test_allocations.py."""

import pytest

import locotest

PHYSX = [e for e in ("physx", "physx-articulation") if e in locotest.engines()]
pytestmark = pytest.mark.skipif(not PHYSX, reason="this build has no PhysX adapter")


def walk_hash(engine, steps=1500, **options):
    w = locotest.World(engine, **options)
    w.add_character("bipv3", controller="normal")
    w.step(steps)
    return w.state_hash()


@pytest.mark.parametrize("engine", PHYSX)
def test_every_broad_phase_gives_the_same_walk(engine):
    # the broad phase only finds the pairs of bounds that overlap; PhysX orders them alike, so the contacts and
    # the solver see the same work in the same order
    assert locotest.World(engine).options["broad_phase"] == "sap"
    hashes = {bp: walk_hash(engine, broad_phase=bp) for bp in ("sap", "abp", "pabp")}
    assert len(set(hashes.values())) == 1, hashes


@pytest.mark.parametrize("engine", PHYSX)
def test_an_unknown_broad_phase_is_named(engine):
    with pytest.raises(ValueError, match=r"broad_phase.*'mbp'|'mbp'.*broad_phase"):
        locotest.World(engine, broad_phase="mbp")


def test_worlds_past_the_thread_key_limit_are_refused_not_fatal():
    # PhysX 5.3 takes a pthread key per scene and, when none is left, deletes key 0 (Python's thread-state key)
    # as the scene goes: 2,000 worlds ended the process once they were released. Now the world past the limit
    # is a RuntimeError naming it, and releasing all of them leaves the interpreter whole.
    import gc
    import threading

    engine = PHYSX[0]
    worlds = []
    with pytest.raises(RuntimeError, match=r"thread-local key.*PhysX worlds are alive.*shared_world=True"):
        for _ in range(1100):
            worlds.append(locotest.World(engine))
    assert 900 < len(worlds) < 1024
    del worlds
    gc.collect()
    w = locotest.World(engine)
    w.add_character("bipv3", controller="normal")
    w.step(3000)  # Ctrl-C is checked during the step, from C++ with the GIL taken again
    t = threading.Thread(target=lambda: w.step(10))  # a new thread: a new thread state
    t.start()
    t.join()
    assert w.time > 1.5
