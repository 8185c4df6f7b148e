"""The original's terrain term (docs/controller.md#terrain): the swing-foot target rises by 1.5 x the terrain
height the World's oracle gives 0.1 s ahead of the swing foot. It is zero on flat ground, where nothing of it
runs (the golden instants and the stored hashes pin that), and on a step it is exactly 1.5 x the height at the
look-ahead point, which is the swing foot's centre of mass plus 0.1 s of its velocity. The project's own
adaptations (World.add_character(terrain_adaptation=...)) are switchable and leave flat ground alone."""
import numpy as np
import pytest

import locotest
from locotest import terrain as T

_testing = pytest.importorskip("locotest._testing")


def _swing_foot(w, c):
    return w.body_names(c).index("rFoot" if w.controller(c).stance == "left" else "lFoot")


def test_the_unplanned_for_height_is_zero_on_flat_ground():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    steps = _testing._traced_steps(w._core, c, 800)
    assert {s["unplanned_height"] for s in steps} == {0.0}
    assert {tuple(s["unplanned_probe"]) for s in steps} == {(0.0, 0.0, 0.0)}  # the oracle is not even asked


def test_on_a_step_it_is_one_and_a_half_times_the_terrain_height_at_the_look_ahead_point():
    # a block 0.1 m high from 0.2 m ahead, just clear of the toes: the look-ahead point reaches it after 1 s
    w = locotest.World("ode", terrain=T.single_step(rise=0.1, distance=0.2, length=3.0))
    c = w.add_character("instant", controller="normal")
    on_step = 0
    for _ in range(2800):  # 1.4 s
        foot = _swing_foot(w, c)
        s = w.body_states(c)[foot]  # before the step: what the controller computes from
        expected = s[0:3] + 0.1 * s[7:10]
        traced = _testing._traced_steps(w._core, c, 1)[0]
        probe = np.array(traced["unplanned_probe"])
        assert np.abs(probe - expected).max() < 1e-12
        height = w.terrain_height(probe[0], probe[2])
        assert abs(traced["unplanned_height"] - 1.5 * height) <= 1e-12
        on_step += height > 0.05
        # the swing-foot target carries it: height curve + panic height + unplanned-for height + style delta
        assert traced["target_now_world"][1] == pytest.approx(
            traced["height_curve_value"] + traced["panic_height"] + traced["unplanned_height"] +
            traced["style_delta"][1], abs=1e-12)
        if w.fallen(c):
            break
    assert on_step > 50, "the look-ahead point never reached the step"


def test_the_adaptation_is_off_by_default_and_refuses_unknown_names():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    assert w.terrain_adaptation(c) == "off"
    assert w.controller(c)._terrain_adaptation == locotest.world.TERRAIN_ADAPTATIONS["off"]
    with pytest.raises(ValueError, match=r"unknown terrain_adaptation 'on'; expected one of: off, swing, full"):
        w.add_character("instant", controller="normal", terrain_adaptation="on", offset=(2, 0, 0))
    with pytest.raises(ValueError, match="needs a controller"):
        w.add_character("instant", terrain_adaptation="swing", offset=(2, 0, 0))


def test_flat_ground_is_unchanged_with_every_adaptation_on():
    def walk(adaptation, terrain=None):
        w = locotest.World("ode", threads=1, terrain=terrain)
        w.add_character("instant", controller="normal", terrain_adaptation=adaptation)
        w.run(0.6)
        return w.state_hash()

    off = walk("off")
    assert walk("swing") == walk("full") == off
    # terrain far ahead: the ground under the walk is still flat and the walk the same bits
    far = T.staircase(distance=50.0)
    assert walk("off", far) == walk("swing", far) == walk("full", far) == off


def test_the_adaptation_survives_a_reset_and_goes_into_the_recording(tmp_path):
    w = locotest.World("ode", terrain=T.slope(5.0, distance=0.5))
    c = w.add_character("instant", controller="normal", terrain_adaptation="full")
    w.run(0.2)
    w.reset()
    assert w.terrain_adaptation(c) == "full"
    assert w.controller(c)._terrain_adaptation["swing_from_ground"] is True
    rec = w.record(c, hz=30)
    w.run(0.1)
    assert rec.terrain_adaptation == "full" and rec.metadata()["terrain_adaptation"] == "full"
    assert locotest.load_recording(rec.save(tmp_path / "a.npz")).terrain_adaptation == "full"
