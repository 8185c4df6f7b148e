"""The controller walks the nine styles like the original does on ODE (python/locotest/data/original.json), for
20 s on every engine, recovers from the original's pushes and follows speed and heading requests. Each walk's
trajectory is pinned bit for bit by tests/regression (2 s of every style x character x engine); these are the
outcomes over whole walks."""
import math

import numpy as np
import pytest

import locotest
from locotest import analysis
from locotest.data import original
from helpers import assert_walks_like

ORIGINAL = original()
STYLES = list(ORIGINAL["styles"]["instant"])
ODE_ENGINES = [e for e in ("ode", "ode-quick") if e in locotest.engines()]
ENGINES = locotest.engines()
WALK_SECONDS = 20.0   # at least 33 steps of 0.6 s


def steps_of(r):
    return r["gait_steps"]


def fell_text(r):
    return f"fell at {r['fall_time']:.2f} s after {steps_of(r)} steps"


@pytest.mark.parametrize("engine", [e for e in ENGINES if e not in ODE_ENGINES])
@pytest.mark.parametrize("style", STYLES)
def test_every_style_walks_on_instant(walk, engine, style):
    # the LocoTest study found all nine styles walking on each of its engines
    r = walk(engine, "instant", style, WALK_SECONDS)
    assert not r["fell"], fell_text(r)
    assert steps_of(r) >= 30
    ref = ORIGINAL["styles"]["instant"][style]
    rec = r["recording"]
    # the step clock is the controller's, the speed the engine's: the timing holds, the direction of travel too
    assert analysis.mean_step_duration(rec, 5, 25) == pytest.approx(ref["step_duration"], rel=0.05)
    speed = analysis.mean_speed(rec, 5, 25)
    assert np.sign(speed) == np.sign(ref["speed"]) or abs(ref["speed"]) < 0.05


# bipv3 outcomes that differ from the original's, measured (20 s, dt = 0.5 ms): walks (True) or falls (False)
BIPV3_OTHERWISE = {
    ("physx", "sneak"): False,              # falls at 2.77 s
    ("physx-articulation", "jump"): True,   # walks backwards, 40 steps
}


@pytest.mark.parametrize("engine", [e for e in ENGINES if e not in ODE_ENGINES])
@pytest.mark.parametrize("style", STYLES)
def test_bipv3_walks_or_falls_as_measured(walk, engine, style, record_property):
    # bipv3 is not the character the styles were authored on: on bullet, dart and mujoco it walks the styles the
    # original walks and falls in happy and jump; the engines whose outcome differs are listed with it
    r = walk(engine, "bipv3", style, WALK_SECONDS)
    record_property("outcome", fell_text(r) if r["fell"] else "walks")
    assert not r["diverged"], r["error"]
    walks_here = BIPV3_OTHERWISE.get((engine, style), ORIGINAL["styles"]["bipv3"][style]["walks"])
    if walks_here:
        assert not r["fell"] and steps_of(r) >= 30, fell_text(r)
    else:
        assert r["fell"], f"walked {steps_of(r)} steps"


@pytest.mark.parametrize("engine", [e for e in ENGINES if e != "ode"])
def test_normal_walk_is_close_to_ode(walk, engine):
    a = walk("ode", "instant", "normal", WALK_SECONDS)["recording"]
    b = walk(engine, "instant", "normal", WALK_SECONDS)["recording"]
    d = analysis.motion_distance(b, a, first_step=5, steps=10, hz=30)
    # the study: 1.2e-2 to 5.9e-2 for Bullet, up to 8.3e-1 for PhysX
    assert np.isfinite(d) and d < 0.1, f"{engine} vs ode: {d:.3e}"


CASES = [(e, ch, s) for e in ODE_ENGINES for ch in ("instant", "bipv3") for s in STYLES]


@pytest.mark.parametrize("engine,character,style", CASES)
def test_walks_or_falls_as_the_original(walk, engine, character, style):
    r = walk(engine, character, style, WALK_SECONDS)
    ref = ORIGINAL["styles"][character][style]
    walks_in_original = ref["walks"] if engine == "ode" else ref["quick_walks"]
    if walks_in_original:
        assert not r["fell"], f"{fell_text(r)}; the original walks"
        assert steps_of(r) >= 30, f"only {steps_of(r)} steps in {WALK_SECONDS} s"
    else:
        assert r["fell"], f"walked {steps_of(r)} steps; the original falls at {ref.get('fall_time')} s"


@pytest.mark.parametrize("engine,character,style", [c for c in CASES if ORIGINAL["styles"][c[1]][c[2]]["walks"]])
def test_speed_and_step_duration_match_the_original(walk, engine, character, style):
    ref = ORIGINAL["styles"][character][style]
    assert_walks_like(walk(engine, character, style, WALK_SECONDS)["recording"], ref)


@pytest.mark.skipif(len(ODE_ENGINES) < 2, reason="needs ode and ode-quick")
@pytest.mark.parametrize("character,style", [(ch, s) for ch in ("instant", "bipv3") for s in STYLES
                                             if ORIGINAL["styles"][ch][s]["walks"]])
def test_ode_quick_motion_is_close_to_ode(walk, character, style):
    a = walk("ode", character, style, WALK_SECONDS)["recording"]
    b = walk("ode-quick", character, style, WALK_SECONDS)["recording"]
    d = analysis.motion_distance(b, a, first_step=5, steps=10, hz=30)
    assert np.isfinite(d)
    assert d < 2e-2, f"distance ode-quick vs ode {d:.2e} (the original measured up to 1e-2)"


def is_study_push(p):
    return p["character"] == "instant" and p["body"] == "torso" and p["force"][0] > 0 and p["onset_step"] == 9


# the original's push outcomes were measured with dWorldStep: every one of them on ode; the study's push (Table 7)
# on every other engine too. Other pushes on other engines are results, in the report's Table 7, not behaviour.
PUSH_CASES = [(e, p) for e in ENGINES for p in ORIGINAL["pushes"] if e == "ode" or is_study_push(p)]


@pytest.mark.parametrize("engine,push", PUSH_CASES,
                         ids=[f"{e}-{p['character']}-{p['body']}-{p['force'][0]:+d}-step{p['onset_step']}"
                              for e, p in PUSH_CASES])
def test_push_recovery(walk, engine, push):
    onset = push["onset_step"]
    r = walk(engine, push["character"], "normal", (onset + 12) * 0.6 + 0.5,
             push=dict(body=push["body"], force=push["force"], duration=ORIGINAL["push_duration"],
                       onset_step=onset))
    assert r["push_step"] == onset and not r["diverged"], r["error"]
    if not push["recovers"]:
        # the original falls here, at fall_time
        assert r["fell"], f"recovered ({steps_of(r)} steps); the original falls at {push['fall_time']} s"
        assert r["fall_time"] == pytest.approx(push["fall_time"], abs=1.0)
        return
    assert not r["fell"], f"{fell_text(r)}; the original recovers"
    # recovering is getting the gait back: steps onset+10/+11 closer than half the just-after distance to the
    # two steps before the push (the study's cycles 8/9, counted from 1). How many steps the stumble itself
    # lasts is chaotic: the hardest pushes' steps 14/15 went from 0.95 to 1.10 times the just-after distance
    # between two builds whose arithmetic differs in the last bits, while on ode steps 20/21 stayed below 0.06
    # times it (Bullet's walk settles at 0.31 times it after the study's push)
    rec = r["recording"]
    before, just_after, back = (onset - 2, onset - 1), (onset, onset + 1), (onset + 10, onset + 11)
    d_after = analysis.steps_distance(rec, just_after, before)
    d_back = analysis.steps_distance(rec, back, before)
    assert d_back < 0.5 * d_after, f"steps {back} still {d_back:.4f} from {before} (just after: {d_after:.4f})"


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


def run_to_step(w, c, step):
    ctl = w.controller(c)
    while ctl.cycle < step:
        w.step(1)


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
