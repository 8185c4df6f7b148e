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
    # an engine written in Python (drake) steps its worlds one at a time, under the GIL: its World takes one thread
    assert b.threads == (2 if locotest.engine_info(engine)["concurrent"] else 1)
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
    # a float32 engine (physx) rounds positions 3 m from the origin otherwise (ulp 2.4e-7 m), and the walk
    # amplifies that: measured 6 mm after 0.5 s
    atol = 1e-9 if alone.engine_info["precision"] == "double" else 0.02
    assert np.allclose(moved, alone.body_positions(c), atol=atol)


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


@pytest.mark.parametrize("engine", locotest.engines())
def test_blocks_of_steps_match_lockstep(engine):
    # one call steps each character its whole block in a row; one step per call keeps them in lockstep
    block, lock = crowd(engine, 3, threads=2), crowd(engine, 3, threads=2)
    rb, rl = block.record(1, hz=30), lock.record(1, hz=30)
    block.step(900)
    for _ in range(900):
        lock.step(1)
    assert block.time == lock.time == pytest.approx(0.45)
    assert block.state_hash() == lock.state_hash()
    assert np.array_equal(rb.time, rl.time) and np.array_equal(rb.com_root, rl.com_root)
    assert np.array_equal(rb.phase, rl.phase)


@pytest.mark.parametrize("n", [1, 2])
def test_run_stops_at_the_step_of_the_fall(n):
    # a ragdoll falls within a second; with two characters the walking one stops with it
    def world():
        w = locotest.World("ode", threads=2)
        w.add_character("instant", controller=None)
        if n == 2:
            w.add_character("instant", controller="normal", offset=(3.0, 0.0, 0.0))
        return w

    a, b = world(), world()
    result = a.run(3.0, stop_on_fall=True)
    steps = 0
    while not b.fallen(0):
        b.step(1)
        steps += 1
    assert 0 < result.physics_steps == steps < 6000
    assert a.fall_time(0) == b.fall_time(0) == pytest.approx(a.time)
    assert a.state_hash() == b.state_hash()


@pytest.mark.parametrize("engine", locotest.engines())
def test_a_blow_up_on_a_worker_thread_is_an_exception(engine):
    w = crowd(engine, 3, threads=2)
    joints = w.joint_angles(1).shape[0]
    w.set_joint_torques(1, np.full((joints, 3), 1e9))
    with pytest.raises(locotest.SimulationDivergedError, match="character 1"):
        w.step(200)
    with pytest.raises(RuntimeError, match="unusable"):
        w.step(1)


_RNG_SCRIPT = """
import locotest
from locotest import _core
w = locotest.World("ode-quick", threads=2)
for i in range(4):
    w.add_character("instant", controller="normal", offset=(3.0 * i, 0.0, 0.0))
w.step(1200)
print(hex(w.state_hash()), locotest.engine_info("ode-quick")["details"]["quickstep_rng"])
"""


@pytest.mark.skipif("ode-quick" not in locotest.engines(), reason="ode-quick not built")
def test_ode_quick_worlds_draw_from_streams_of_their_own():
    # quickstep's random row order comes from one process-wide seed in ODE; with the per-thread stream
    # the worlds step in parallel, without it one at a time: the same bits either way
    import os
    import subprocess
    import sys

    def run(env):
        out = subprocess.run([sys.executable, "-c", _RNG_SCRIPT], env={**os.environ, **env}, check=True,
                             capture_output=True, text=True).stdout.split(maxsplit=1)
        return out[0], out[1].strip()

    hooked, plain = run({}), run({"LOCOTEST_NO_ODE_RNG": "1"})
    assert hooked[1] == "per-thread streams"
    assert plain[1].startswith("serialised")
    assert hooked[0] == plain[0]


@pytest.mark.parametrize("engine", locotest.engines())
def test_a_hundred_characters_each_see_all_their_contacts(engine):
    # the original kept feedback for 200 contacts per step and dropped the rest; here every character of
    # a crowd sees exactly the contacts and forces it would see alone
    w = locotest.World(engine, threads=2)
    for i in range(100):
        w.add_character("bipv3", controller="normal", offset=(3.0 * (i % 10), 0.0, 3.0 * (i // 10)))
    alone = locotest.World(engine, threads=1)
    alone.add_character("bipv3", controller="normal")
    w.step(100)  # both feet down: 8 contacts each, 800 in the step
    alone.step(100)
    double = alone.engine_info["precision"] == "double"
    # physx's hard contacts chatter: its bipv3 lands on 1 to 4 points from the 250th step on; step on to 3
    for _ in range(20):
        if len(alone.contacts(0)["body"]) >= 3:
            break
        w.step(10)
        alone.step(10)
    lone = alone.contacts(0)
    assert len(lone["body"]) >= 3
    total = 0
    for c in range(100):
        seen = w.contacts(c)
        total += len(seen["body"])
        # a float32 engine rounds a character away from the origin otherwise (test_each_character_walks_as_if_
        # alone): there the one at the origin is compared, and every contact of the crowd must be seen
        if double or c == 0:
            assert np.array_equal(seen["body"], lone["body"])
            assert np.allclose(seen["force"], lone["force"], rtol=1e-6, atol=1e-6)
    assert total > 200 and (not double or total == 100 * len(lone["body"]))
