"""Same inputs, same bits; a reset replays from the start with the world's settings kept."""
import numpy as np

import locotest


def test_reset_keeps_max_speed_and_fall_height(engine):
    w = locotest.World(engine=engine)
    w.add_character("instant", controller="normal")
    w.max_speed, w.fall_height = 7.5, 0.2
    w.reset()
    assert (w.max_speed, w.fall_height) == (7.5, 0.2)


def test_same_inputs_same_bits(engine, character):
    def run():
        w = locotest.World(engine=engine)
        c = w.add_character(character, start="identity")
        w.push(c, "torso", force=(30, 0, -50), duration=0.1)
        w.step(1000)
        return w.state_hash(), w.body_states(c)
    (h1, s1), (h2, s2) = run(), run()
    assert h1 == h2, f"{engine}: {h1:#x} != {h2:#x}"
    assert np.array_equal(s1, s2)


def test_reset_replays_from_the_start(engine):
    w = locotest.World(engine=engine)
    c = w.add_character("instant", controller="normal")
    s0 = w.body_states(c)
    w.step(500)
    h = w.state_hash()
    w.reset()
    assert w.time == 0.0
    assert np.array_equal(w.body_states(c), s0)
    w.step(500)
    assert w.state_hash() == h
