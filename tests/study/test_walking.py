"""The controller walks the nine styles like the original does on ODE (python/locotest/data/original.json)."""
import math

import numpy as np
import pytest

import locotest
from locotest import analysis
from locotest.data import original

ORIGINAL = original()
STYLES = ["inplace", "normal", "happy", "sneak", "chicken", "drunken", "jump", "snake", "wire"]
ODE_ENGINES = [e for e in ("ode", "ode-quick") if e in locotest.engines()]
ENGINES = locotest.engines()
WALK_SECONDS = 20.0   # at least 33 steps of 0.6 s


@pytest.fixture(scope="module")
def walks():
    cache = {}

    def get(engine, character, style):
        key = (engine, character, style)
        if key not in cache:
            w = locotest.World(engine=engine)
            c = w.add_character(character, controller=style)
            rec = w.record(c, hz=30)
            w.run(WALK_SECONDS, stop_on_fall=True)
            cache[key] = (w, c, rec)
        return cache[key]
    return get


# the fast tier keeps the headline case (instant normal on ode: one 20 s walk); the rest are slow
CASES = [pytest.param(e, ch, s, marks=() if (e, ch, s) == ("ode", "instant", "normal") else pytest.mark.slow)
         for e in ODE_ENGINES for ch in ("instant", "bipv3") for s in STYLES]


@pytest.mark.slow
@pytest.mark.parametrize("engine", [e for e in ENGINES if e not in ODE_ENGINES])
@pytest.mark.parametrize("style", STYLES)
def test_every_style_walks_on_instant(walks, engine, style):
    # the LocoTest study found all nine styles walking on each of its engines
    w, c, rec = walks(engine, "instant", style)
    assert not w.fallen(c), f"fell at {w.fall_time(c):.2f} s after {w.controller(c).cycle} steps"
    assert w.controller(c).cycle >= 30
    ref = ORIGINAL["styles"]["instant"][style]
    # the step clock is the controller's, the speed the engine's: the timing holds, the direction of travel too
    assert analysis.mean_step_duration(rec, 5, 25) == pytest.approx(ref["step_duration"], rel=0.05)
    speed = analysis.mean_speed(rec, 5, 25)
    assert np.sign(speed) == np.sign(ref["speed"]) or abs(ref["speed"]) < 0.05


# bipv3 outcomes that differ from the original's, measured (20 s, dt = 0.5 ms): walks (True) or falls (False)
BIPV3_OTHERWISE = {
    ("physx", "sneak"): False,              # falls at 2.77 s
    ("physx-articulation", "jump"): True,   # walks backwards, 40 steps
}


@pytest.mark.slow
@pytest.mark.parametrize("engine", [e for e in ENGINES if e not in ODE_ENGINES])
@pytest.mark.parametrize("style", STYLES)
def test_bipv3_outcome_is_recorded(walks, engine, style, record_property):
    # bipv3 is not the character the styles were authored on: the outcome per engine is a result, recorded in
    # the test report (junit properties); it must be an outcome (walk or fall), never a blow-up
    w, c, rec = walks(engine, "bipv3", style)
    record_property("outcome", f"falls at {w.fall_time(c):.2f} s" if w.fallen(c) else "walks")
    record_property("gait_steps", w.controller(c).cycle)
    assert np.all(np.isfinite(rec.com_world))
    # measured: on bullet and mujoco too, bipv3 walks the styles the original walks and falls in happy and jump;
    # the engines whose outcome differs are listed with it (docs/engines.md has their tables)
    walks_here = BIPV3_OTHERWISE.get((engine, style), ORIGINAL["styles"]["bipv3"][style]["walks"])
    assert w.fallen(c) != walks_here


@pytest.mark.slow
@pytest.mark.parametrize("engine", [e for e in ENGINES if e != "ode"])
def test_normal_walk_is_close_to_ode(walks, engine):
    _, _, a = walks("ode", "instant", "normal")
    _, _, b = walks(engine, "instant", "normal")
    d = analysis.motion_distance(b, a, first_step=5, steps=10, hz=30)
    # the study: 1.2e-2 to 5.9e-2 for Bullet, up to 8.3e-1 for PhysX
    assert np.isfinite(d) and d < 0.1, f"{engine} vs ode: {d:.3e}"


@pytest.mark.parametrize("engine,character,style", CASES)
def test_walks_or_falls_as_the_original(walks, engine, character, style):
    w, c, rec = walks(engine, character, style)
    ref = ORIGINAL["styles"][character][style]
    walks_in_original = ref["walks"] if engine == "ode" else ref["quick_walks"]
    steps = w.controller(c).cycle
    if walks_in_original:
        assert not w.fallen(c), f"fell at {w.fall_time(c):.2f} s after {steps} steps; the original walks"
        assert steps >= 30, f"only {steps} steps in {WALK_SECONDS} s"
    else:
        assert w.fallen(c), f"walked {steps} steps; the original falls at {ref.get('fall_time')} s"


@pytest.mark.parametrize("engine,character,style", CASES)
def test_speed_and_step_duration_match_the_original(walks, engine, character, style):
    ref = ORIGINAL["styles"][character][style]
    if not ref["walks"]:
        pytest.skip("falls in the original: no speed to compare")
    w, c, rec = walks(engine, character, style)
    speed = analysis.mean_speed(rec, 5, 25)
    duration = analysis.mean_step_duration(rec, 5, 25)
    tol = max(0.15 * abs(ref["speed"]), 0.05)
    assert abs(speed - ref["speed"]) <= tol, f"speed {speed:.3f} m/s, original {ref['speed']} (tolerance {tol:.3f})"
    assert abs(duration - ref["step_duration"]) <= 0.05 * ref["step_duration"], \
        f"step duration {duration:.4f} s, original {ref['step_duration']}"


@pytest.mark.slow
@pytest.mark.skipif(len(ODE_ENGINES) < 2, reason="needs ode and ode-quick")
@pytest.mark.parametrize("character,style", [(ch, s) for ch in ("instant", "bipv3") for s in STYLES
                                             if ORIGINAL["styles"][ch][s]["walks"]])
def test_ode_quick_motion_is_close_to_ode(walks, character, style):
    _, _, a = walks("ode", character, style)
    _, _, b = walks("ode-quick", character, style)
    d = analysis.motion_distance(b, a, first_step=5, steps=10, hz=30)
    assert np.isfinite(d)
    assert d < 2e-2, f"distance ode-quick vs ode {d:.2e} (the original measured up to 1e-2)"


def run_to_step(w, c, step):
    ctl = w.controller(c)
    while ctl.cycle < step:
        w.step(1)


PUSHES = [p for p in ORIGINAL["pushes"]]


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("push", PUSHES, ids=lambda p: f"{p['character']}-{p['body']}-{p['force'][0]:+d}-step{p['onset_step']}")
def test_push_recovery(engine, push, record_property):
    w = locotest.World(engine=engine)
    c = w.add_character(push["character"], controller="normal")
    rec = w.record(c, hz=30)
    run_to_step(w, c, push["onset_step"])
    w.push(c, push["body"], force=push["force"], duration=ORIGINAL["push_duration"])
    w.run(max(0.0, (push["onset_step"] + 12) * 0.6 - w.time) + 0.5, stop_on_fall=True)
    if not push["recovers"]:
        # the original falls here; we record what happens, and it must be an outcome, not an error
        return
    study_push = push["character"] == "instant" and push["body"] == "torso" and push["force"][0] > 0 \
        and push["onset_step"] == 9
    if engine != "ode" and not study_push:
        # the original's push outcomes were measured with dWorldStep; on other engines (ode-quick included) a
        # push's outcome is a result (the study's Table 7), recorded
        record_property("outcome", f"falls at {w.fall_time(c):.2f} s" if w.fallen(c) else "recovers")
        assert np.all(np.isfinite(rec.com_world))
        return
    assert not w.fallen(c), f"fell at {w.fall_time(c):.2f} s; the original recovers"
    # recovering is getting the gait back: steps onset+10/+11 closer than half the just-after distance to the
    # two steps before the push (the study's cycles 8/9, counted from 1). How many steps the stumble itself
    # lasts is chaotic: the hardest pushes' steps 14/15 went from 0.95 to 1.10 times the just-after distance
    # between two builds whose arithmetic differs in the last bits, while on ode steps 20/21 stayed below 0.06
    # times it (Bullet's walk settles at 0.31 times it after the study's push)
    onset = push["onset_step"]
    before, just_after, back = (onset - 2, onset - 1), (onset, onset + 1), (onset + 10, onset + 11)
    d_after = analysis.steps_distance(rec, just_after, before)
    d_back = analysis.steps_distance(rec, back, before)
    assert d_back < 0.5 * d_after, f"steps {back} still {d_back:.4f} from {before} (just after: {d_after:.4f})"


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("character", ["instant", "bipv3"])
@pytest.mark.parametrize("new_speed", [0.3, 2.0])
def test_changing_the_desired_speed_changes_the_reached_speed(engine, character, new_speed):
    w = locotest.World(engine=engine)
    c = w.add_character(character, controller="normal")
    ctl = w.controller(c)
    rec = w.record(c, hz=30)
    w.run(10.0)
    k = ctl.cycle
    before = analysis.mean_speed(rec, 5, k)
    ctl.speed = new_speed
    w.run(12.0)
    after = analysis.mean_speed(rec, k + 4, ctl.cycle)
    assert not w.fallen(c)
    # the original's foot placement shortens the step by v/20 and its virtual force pushes towards v:
    # a lower request walks slower, a higher one faster
    assert (after - before) * (new_speed - 1.0) > 0, f"speed {before:.3f} -> {after:.3f} for a request of {new_speed}"
    assert abs(after - before) > 0.1


@pytest.mark.slow
@pytest.mark.parametrize("engine", ODE_ENGINES)
@pytest.mark.parametrize("character", ["instant", "bipv3"])
def test_heading_change_of_90_degrees(engine, character):
    w = locotest.World(engine=engine)
    c = w.add_character(character, controller="normal")
    ctl = w.controller(c)
    w.run(6.0)
    k0 = ctl.cycle
    ctl.heading = math.pi / 2
    run_to_step(w, c, k0 + 10)
    assert not w.fallen(c)
    assert abs(math.degrees(ctl.heading_now) - 90.0) <= 10.0, f"heading {math.degrees(ctl.heading_now):.1f} deg"


@pytest.mark.parametrize("engine", ENGINES)
def test_same_walk_same_bits(engine):
    def run():
        w = locotest.World(engine=engine)
        w.add_character("instant", controller="happy")
        w.run(3.0)
        return w.state_hash()
    assert run() == run()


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


def test_recording_arrays():
    w = locotest.World()
    c = w.add_character("bipv3", controller="normal")
    rec = w.record(c, hz=30)
    w.run(2.0)
    n = len(rec)
    assert n == 61
    assert rec.com_world.shape == (n, 16, 3) and rec.com_root.shape == (n, 16, 3)
    assert rec.grf.shape == (n, 2, 3) and rec.stance.shape == (n,)
    assert set(np.unique(rec.stance)) <= {0, 1}
    # the root's own COM is the origin of the root frame
    assert np.abs(rec.com_root[:, 0]).max() < 1e-12
    # standing on the ground, the feet carry the weight on average
    assert np.mean(rec.grf[:, :, 1].sum(axis=1)) == pytest.approx(70.4 * 9.8, rel=0.15)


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
