"""The suite catches a broken engine: a scratch Python engine that gets the joint torque sign wrong fails the
torque-sign check, while the same engine with the sign right passes it."""
import numpy as np
import pytest

import locotest
import test_joints

BASE = "ode"


class Relay(locotest.PythonEngine):
    """An engine in Python that relays every call to a World of a built-in engine; ``sign`` -1 applies each
    joint torque the wrong way round (-tau on the parent, +tau on the child)."""

    sign = 1.0

    def __init__(self, options):
        self.w = locotest.World(BASE, dt=test_joints.DT, gravity=options["gravity"])
        self.torques = {}

    def add_character(self, model, pose):
        c = self.w.add_character(locotest.character_path(model["name"]), start="identity")
        self.w.set_state(c, np.asarray(pose))
        return c

    def fix_root(self, character, fixed):
        self.w.fix_root(character, fixed)

    def set_bodies(self, character, states):
        self.w.set_state(character, np.asarray(states))

    def read_bodies(self, character, out):
        out[:] = self.w.body_states(character)

    def add_joint_torques(self, character, torques):
        self.torques[character] = self.sign * np.array(torques)

    def add_body_wrench(self, character, body, force, torque):
        self.w.push(character, int(body), force=tuple(force), torque=tuple(torque), duration=self.w.dt)

    def step(self, dt):
        for c, tau in self.torques.items():
            self.w.set_joint_torques(c, tau)
        self.w.step(1)
        self.torques = {}

    def contacts(self, character):
        ct = self.w.contacts(character)
        return np.column_stack([ct["body"], ct["point"], ct["force"]]) if len(ct["body"]) else np.zeros((0, 7))


class WrongSign(Relay):
    sign = -1.0


@pytest.fixture
def scratch():
    if BASE not in locotest.engines():
        pytest.skip(f"the scratch engine relays to {BASE}")
    gravity = next(o for o in locotest.engine_options(BASE) if o["name"] == "gravity")
    names = {"scratch-relay": Relay, "scratch-wrong-sign": WrongSign}
    for name, cls in names.items():
        locotest.register_engine(name, cls, options=[gravity], library="test", solver=f"{BASE} relayed", replace=True)
    yield names
    for name in names:
        locotest.unregister_engine(name)


# ball joints: the identity pose is clear of their stops whichever way the torque turns them
@pytest.mark.parametrize("joint,tau", [("lHip", (3.0, 1.0, -2.0)), ("pelvis_lowerback", (0, 6.0, 0))])
def test_the_torque_sign_check_fails_on_an_engine_with_the_sign_wrong(scratch, joint, tau):
    check = test_joints.test_a_joint_torque_turns_the_parent_about_plus_tau_and_the_child_about_minus_tau
    check("scratch-relay", joint, tau)
    with pytest.raises(AssertionError, match="the child side got \\+1"):
        check("scratch-wrong-sign", joint, tau)
