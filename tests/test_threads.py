"""Many characters, threads and batches of worlds: results do not depend on how they are stepped."""
import numpy as np
import pytest

import locotest


def crowd(engine, n, threads, shared=False, style="normal"):
    w = locotest.World(engine, threads=threads, shared_world=shared)
    for i in range(n):
        w.add_character("instant", controller=style, offset=(3.0 * (i % 3), 0.0, 3.0 * (i // 3)))
    return w


@pytest.mark.parametrize("engine", locotest.engines())
def test_threads_give_the_same_bits(engine):
    a, b = crowd(engine, 6, threads=1), crowd(engine, 6, threads=2)
    assert b.threads == 2
    a.step(1500)
    b.step(1500)
    assert a.state_hash() == b.state_hash()


@pytest.mark.parametrize("engine", locotest.engines())
def test_each_character_walks_as_if_alone(engine):
    w = crowd(engine, 4, threads=2)
    alone = locotest.World(engine, threads=1)
    c = alone.add_character("instant", controller="normal")
    w.step(1000)
    alone.step(1000)
    # character 0 sits where the lone one does; the others are the same walk moved by their offset
    assert np.array_equal(w.body_states(0), alone.body_states(c))
    moved = w.body_positions(3) - np.array([0.0, 0.0, 3.0])
    assert np.allclose(moved, alone.body_positions(c), atol=1e-9)


def test_batches_of_worlds_match_stepping_each_alone():
    worlds = [crowd("ode", 2, threads=1, style=s) for s in ("normal", "happy", "sneak")]
    lone = [crowd("ode", 2, threads=1, style=s) for s in ("normal", "happy", "sneak")]
    locotest.step_worlds(worlds, 800, threads=2)
    for w in lone:
        w.step(800)
    assert [w.state_hash() for w in worlds] == [w.state_hash() for w in lone]


def test_batch_reports_a_divergence():
    good = crowd("ode", 1, threads=1)
    bad = locotest.World("ode", dt=0.01)
    bad.add_character("instant", controller="normal")
    with pytest.raises(locotest.SimulationDivergedError):
        locotest.step_worlds([good, bad], 400)


def test_bad_thread_count():
    with pytest.raises(ValueError, match="threads"):
        locotest.World("ode", threads=-2)
