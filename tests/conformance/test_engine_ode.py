"""ODE's own options (the rest of its checks: the engine-neutral ones in this folder)."""
import pytest

import locotest

ODE_ENGINES = [e for e in ("ode", "ode-quick") if e in locotest.engines()]


@pytest.mark.parametrize("engine", ODE_ENGINES)
def test_hash_space_broad_phase_walks_the_same_walk(engine):
    # the original's hash space and the direct test against the ground find the same pairs and contacts
    walks = []
    for broadphase in ("ground", "hash"):
        w = locotest.World(engine, broadphase=broadphase)
        w.add_character("instant", controller="normal")
        w.step(6000)
        walks.append(w.state_hash())
    assert walks[0] == walks[1]
