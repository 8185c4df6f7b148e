"""The headline walk on ode (instant, normal, 20 s) against the original's outcome, and the controller's
parameters as the API exposes them. Every other style, character and engine: tests/study/test_walking.py."""
import pytest

import locotest
from locotest.data import original
from helpers import assert_walks_like

REF = original()["styles"]["instant"]["normal"]


@pytest.fixture(scope="module")
def headline():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(20.0, stop_on_fall=True)
    return w, c, rec


def test_the_normal_walk_walks_as_the_original(headline):
    w, c, _ = headline
    steps = w.controller(c).cycle
    assert not w.fallen(c), f"fell at {w.fall_time(c):.2f} s after {steps} steps; the original walks"
    assert steps >= 30, f"only {steps} steps in 20 s"


def test_the_normal_walk_has_the_originals_speed_and_step_duration(headline):
    assert_walks_like(headline[2], REF)


def test_controller_parameters_round_trip():
    w = locotest.World()
    c = w.add_character("instant", controller="sneak")
    ctl = w.controller(c)
    assert (ctl.speed, ctl.cycle_duration, ctl.step_width) == (1.5, 0.6, 0.14)
    ctl.step_width = 0.2
    ctl.sideways_speed = 0.1
    assert ctl.step_width == 0.2 and ctl.sideways_speed == 0.1
    assert ctl.stance == "left" and ctl.phase == 0.0 and ctl.cycle == 0
    with pytest.raises(ValueError):
        ctl.cycle_duration = -1.0
    with pytest.raises(AttributeError):
        ctl.phase = 0.5


def test_unknown_style_lists_the_shipped_ones():
    with pytest.raises(ValueError) as e:
        locotest.World().add_character("instant", controller="moonwalk")
    assert "unknown controller 'moonwalk'" in str(e.value) and "normal" in str(e.value)
