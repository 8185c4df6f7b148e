"""The controller's finite-state machine and behaviour layer, driven with explicit body states (no engine):
stance changes on time-out and on swing-foot contact, requests taking effect, heading turns, determinism."""
import json
import math
from pathlib import Path

import pytest

_testing = pytest.importorskip("locotest._testing", reason="built without LOCOTEST_BUILD_TESTING")

ROOT = Path(__file__).resolve().parents[2]
CONTROLLERS = ROOT / "python" / "locotest" / "data" / "controllers"
CHARACTERS = ROOT / "python" / "locotest" / "data" / "characters"
DT = 0.0005


def identity_pose(character="bipv3"):
    """Body rows (position, quaternion wxyz, velocity, angular velocity) of the character's identity pose."""
    doc = json.loads((CHARACTERS / f"{character}.json").read_text())
    rows = [list(b["position"]) + [1.0, 0.0, 0.0, 0.0] + [0.0] * 6 for b in doc["bodies"]]
    names = [b["name"] for b in doc["bodies"]]
    return rows, names


def probe(style="normal", character="bipv3"):
    p = _testing._ControllerProbe(str(CHARACTERS / f"{character}.json"), str(CONTROLLERS / f"{style}.json"))
    rows, names = identity_pose(character)
    p.reset(rows)
    return p, rows, names


def step(p, rows, contacts=()):
    tau = p.compute(rows, list(contacts))
    p.post_step(rows, list(contacts), DT)
    return tau


def test_reset_starts_in_left_stance_with_the_requested_duration():
    p, rows, _ = probe("happy")  # happy's file says 0.71 s; the study requests 0.5 s
    assert (p.stance, p.phase, p.cycle) == (0, 0.0, 0)
    assert p.state_duration == 0.5
    assert (p.speed, p.step_width, p.cycle_duration, p.heading) == (2.0, 0.1, 0.5, 0.0)


def test_a_step_times_out_at_phase_one():
    p, rows, _ = probe("normal")
    n = 0
    while p.stance == 0:
        step(p, rows)
        n += 1
        assert n <= 1201
    assert n in (1200, 1201)  # 0.6 s of 0.5 ms steps, up to rounding of the phase sum
    assert (p.stance, p.phase, p.cycle) == (1, 0.0, 1)


def test_swing_foot_contact_ends_the_step_after_half_phase():
    p, rows, names = probe("normal")
    swing_foot = names.index("rFoot")
    light = [(swing_foot, rows[swing_foot][:3], (0.0, 15.0, 0.0))]
    firm = [(swing_foot, rows[swing_foot][:3], (0.0, 25.0, 0.0))]
    for _ in range(300):  # phase 0.25: a firm touch-down does not count yet
        step(p, rows, firm)
    assert p.stance == 0
    while p.phase <= 0.5:
        step(p, rows)
    step(p, rows, light)  # 15 N is below the 20 N threshold
    assert p.stance == 0
    step(p, rows, firm)
    assert (p.stance, p.phase, p.cycle) == (1, 0.0, 1)


def test_cycle_duration_applies_at_the_next_stance_change():
    p, rows, _ = probe("normal")
    step(p, rows)
    p.cycle_duration = 0.4
    assert p.state_duration == 0.6
    while p.stance == 0:
        step(p, rows)
    assert p.state_duration == 0.4
    n = 0
    while p.stance == 1:
        step(p, rows)
        n += 1
    assert n in (800, 801)


def test_small_heading_request_turns_the_desired_heading_at_2_rad_per_s():
    p, rows, _ = probe("normal")
    step(p, rows)  # the start-up request of heading 0 completes at once
    assert not p.turning and p.desired_heading == 0.0
    p.heading = 0.5
    assert p.turning
    for _ in range(100):
        step(p, rows)
    assert p.desired_heading == pytest.approx(100 * 2.0 * DT)
    assert p.heading_now == 0.0  # the bodies did not move


def test_large_heading_request_waits_and_turns_in_two_legs():
    p, rows, _ = probe("normal")
    step(p, rows)
    p.cycle_duration = 1.0  # long steps, so that the first leg of the turn completes within one
    p.heading = 2.0  # more than 1 rad: starts at the next stance change
    assert not p.turning
    while p.stance == 0:
        step(p, rows)
        assert p.desired_heading == 0.0
    # right stance and a left turn of more than 1.5 rad: the first leg stops at 1.4 rad
    assert p.turning
    for _ in range(1600):
        step(p, rows)
        assert p.desired_heading <= 1.4 + 1e-12
    assert p.stance == 1
    assert p.desired_heading == pytest.approx(1.4, abs=0.011)
    while p.stance == 1:
        step(p, rows)
    for _ in range(700):  # the rest is requested at the following stance change
        step(p, rows)
    assert p.desired_heading == pytest.approx(2.0, abs=0.011)


def test_same_inputs_same_bits():
    a, rows, names = probe("happy", "instant")
    b, _, _ = probe("happy", "instant")
    foot = names.index("lFoot")
    contacts = [(foot, rows[foot][:3], (3.0, 400.0, -2.0))]
    for i in range(50):
        ta, tb = step(a, rows, contacts), step(b, rows, contacts)
        assert ta == tb, f"step {i}"
        assert all(math.isfinite(x) for t in ta for x in t)


@pytest.mark.parametrize("attr,value", [("cycle_duration", 0.0), ("cycle_duration", -0.5), ("step_width", -0.1),
                                        ("speed", math.nan), ("heading", math.inf)])
def test_requests_are_validated(attr, value):
    p, _, _ = probe()
    with pytest.raises(ValueError, match=attr):
        setattr(p, attr, value)


def test_post_step_rejects_a_bad_dt():
    p, rows, _ = probe()
    with pytest.raises(ValueError, match="dt"):
        p.post_step(rows, [], 0.0)
