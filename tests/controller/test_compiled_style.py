"""A style is compiled once per character model and shared; what changes step to step stays per character."""
import numpy as np
import pytest

import locotest
from locotest import _core, character_path, controller_path

_testing = pytest.importorskip("locotest._testing", reason="built without LOCOTEST_BUILD_TESTING")
ENGINE = locotest.engines()[0]


def _world(*pairs):
    w = _core.World(ENGINE, 5e-4, threads=1)
    for character, style in pairs:
        c = w.add_character(character_path(character))
        w.set_controller(c, controller_path(style))
    return w


def test_characters_of_one_model_and_style_share_the_compiled_style():
    w = _world(("instant", "normal"), ("instant", "normal"), ("instant", "happy"), ("bipv3", "normal"))
    assert _testing._shares_compiled_style(w, 0, 1)
    assert not _testing._shares_compiled_style(w, 0, 2)  # another style
    assert not _testing._shares_compiled_style(w, 0, 3)  # another model


def test_a_shared_style_walks_each_character_as_if_alone():
    together = _world(("instant", "normal"), ("instant", "normal"))
    alone = _world(("instant", "normal"))
    # the second character walks differently: other requests, other run-time offsets of the shared curves
    together.controller(1).speed = 0.6
    together.controller(1).set_knee_bend(0.1)
    together.controller(1).set_upper_body_pose(0.1, 0.05, 0.0)
    together.step(2000)
    alone.step(2000)
    assert np.array_equal(together.body_states(0), alone.body_states(0))
    assert not np.array_equal(together.body_states(1), alone.body_states(0))
