"""Physics steps and gait steps have names of their own, and "mean speed" has one definition."""
import numpy as np
import pytest

import locotest
from locotest import analysis, gait
from locotest import experiments as ex


def test_run_result_counts_physics_steps():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    r = w.run(1.0)
    assert r.physics_steps == w.steps_taken == 2000
    assert w.controller(c).cycle < 5, "gait steps are the controller's cycle, not physics steps"
    with pytest.deprecated_call():
        assert r.steps == 2000


def test_walk_results_name_both_counts():
    r = ex.run_walk(ex.walk_config("ode", "instant", "normal", seconds=2.0))
    assert r["physics_steps"] == 4000 and 0 < r["gait_steps"] < 10
    assert "steps" not in r


def test_the_walk_summary_uses_the_one_mean_speed():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    res = w.run(16.0)
    s = gait.summarize(rec, w.controller(c), physics_steps=res.physics_steps)
    assert s["mean_speed"] == analysis.mean_speed(rec) and s["speed_steps"] == analysis.SPEED_STEPS == (5, 25)
    assert s["gait_steps"] == w.controller(c).cycle and s["physics_steps"] == 32000
    text = gait.format_summary(s, "ode", "normal", "instant")
    assert "mean speed over steps 5-25:" in text and "32,000 physics steps" in text
    # a walk too short for steps 5-25 says so instead of giving another average
    short = gait.summarize(w.record(c, hz=30), w.controller(c))
    assert np.isnan(short["mean_speed"]) and "not reached" in gait.format_summary(short, "ode", "normal", "instant")
