"""Bad input gets a clear exception naming the argument, the value and what is allowed, on every engine."""
import math

import numpy as np
import pytest

import locotest

# every World call that takes a character handle, with otherwise valid arguments
HANDLE_CALLS = {
    "body_states": lambda w, c: w.body_states(c),
    "body_positions": lambda w, c: w.body_positions(c),
    "body_names": lambda w, c: w.body_names(c),
    "joint_angles": lambda w, c: w.joint_angles(c),
    "contacts": lambda w, c: w.contacts(c),
    "fallen": lambda w, c: w.fallen(c),
    "degrees_of_freedom": lambda w, c: w.degrees_of_freedom(c),
    "engine_mass_properties": lambda w, c: w.engine_mass_properties(c),
    "root_body": lambda w, c: w.root_body(c),
    "fix_root": lambda w, c: w.fix_root(c),
    "hold_pose": lambda w, c: w.hold_pose(c),
    "release_pose": lambda w, c: w.release_pose(c),
    "set_joint_torques": lambda w, c: w.set_joint_torques(c, np.zeros((15, 3))),
    "set_state": lambda w, c: w.set_state(c, w.body_states(0)),
    "push": lambda w, c: w.push(c, body=0, force=(1, 0, 0)),
    "record": lambda w, c: w.record(c),
    "controller": lambda w, c: w.controller(c),
    "capture_torques": lambda w, c: w.capture_torques(c, 10),
    "replay_torques": lambda w, c: w.replay_torques(c, np.zeros((1, 15, 3))),
}


@pytest.mark.parametrize("call", sorted(HANDLE_CALLS))
def test_a_bad_character_handle_names_the_handle_and_the_valid_range(engine, call):
    w = locotest.World(engine=engine)
    w.add_character("instant", controller="normal")
    w.add_character("instant", controller="normal", offset=(2, 0, 0))
    for bad in (2, -1):
        with pytest.raises(IndexError) as e:
            HANDLE_CALLS[call](w, bad)
        msg = str(e.value)
        assert f"character handle {bad}" in msg and "0..1" in msg, f"{call}({bad}): {msg}"


def test_a_world_without_characters_says_so(engine):
    with pytest.raises(IndexError, match="character handle 0 .*no characters"):
        locotest.World(engine=engine).body_states(0)


@pytest.mark.parametrize("states,match", [
    (np.zeros((16, 12)), r"shape \(n_bodies, 13\)"),
    (np.zeros((15, 13)), "one state per body"),
], ids=["columns", "rows"])
def test_a_state_of_the_wrong_shape_is_refused(engine, states, match):
    w = locotest.World(engine=engine)
    c = w.add_character("instant")
    with pytest.raises(ValueError, match=match):
        w.set_state(c, states)


def test_a_non_finite_state_is_refused_and_the_character_kept(engine):
    w = locotest.World(engine=engine)
    c = w.add_character("instant")
    s = w.body_states(c)
    bad = s.copy()
    bad[3, 8] = math.nan
    with pytest.raises(ValueError, match="finite"):
        w.set_state(c, bad)
    w.set_state(c, s)
    w.step(10)
    assert np.all(np.isfinite(w.body_states(c)))


@pytest.mark.parametrize("torques,match", [(np.zeros((14, 3)), "one torque per joint"),
                                           (np.zeros((15, 2)), r"shape \(n_joints, 3\)"),
                                           (np.full((15, 3), math.inf), "finite")],
                         ids=["rows", "columns", "infinite"])
def test_bad_joint_torques_are_refused(engine, torques, match):
    w = locotest.World(engine=engine)
    c = w.add_character("instant")
    with pytest.raises(ValueError, match=match):
        w.set_joint_torques(c, torques)


def test_a_push_on_an_unknown_body_lists_the_bodies(engine):
    w = locotest.World(engine=engine)
    c = w.add_character("instant")
    with pytest.raises(ValueError, match="unknown body 'tail'.*pelvis"):
        w.push(c, "tail", force=(1, 0, 0))
