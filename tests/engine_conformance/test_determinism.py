"""Same inputs, same bits; a reset replays from the start with the world's settings kept."""
import numpy as np

import locotest


def test_reset_keeps_max_speed_and_fall_height(engine):
    w = locotest.World(engine=engine)
    w.add_character("instant", controller="normal")
    w.max_speed, w.fall_height = 7.5, 0.2
    w.reset()
    assert (w.max_speed, w.fall_height) == (7.5, 0.2)
