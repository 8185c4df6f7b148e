"""What only the Bullet adapter promises: its identity, its option messages, and that its stops end where ODE's
do. Every engine-generic check (torque signs, stops, contacts, friction, options by their effect) is in
tests/engine_conformance/."""
import math

import numpy as np
import pytest

import locotest

pytestmark = pytest.mark.skipif("bullet" not in locotest.engines(), reason="this build has no bullet adapter")

DT = 0.0005


def test_engine_info():
    info = locotest.World(engine="bullet").engine_info
    assert info == {"name": "bullet", "library": "Bullet 3.24", "solver": "btSequentialImpulseConstraintSolver",
                    "precision": "double"}


@pytest.mark.parametrize("key,value,match", [
    ("iterations", 2.5, "option 'iterations' expects an integer"),
    ("iterations", 0, "option 'iterations' expects an integer in 1..100000"),
    ("split_impulse", 1, "option 'split_impulse' expects a bool"),
    ("gyroscopic", "sometimes", "option 'gyroscopic' got 'sometimes'"),
    ("gyroscopic", 3, "option 'gyroscopic' expects one of"),
    ("erp", "high", "option 'erp' expects a number"),
    ("erp", 0.0, "option 'erp' expects a value in"),
    ("cfm", -1.0, "option 'cfm' expects a value >= 0"),
    ("gravity", math.nan, "option 'gravity' expects a finite number"),
    ("plane_contact_points", 0, "option 'plane_contact_points' expects an integer in 1..16"),
])
def test_bad_option_values_are_named(key, value, match):
    with pytest.raises(ValueError, match=match):
        locotest.World(engine="bullet", **{key: value})


def _driven(engine, joint, torque_axis, seconds=2.0):
    w = locotest.World(engine=engine, dt=DT, gravity=0.0)
    c = w.add_character("bipv3", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    names = w.joint_names(c)
    j = names.index(joint)
    tau = np.zeros((len(names), 3))
    tau[j] = -40.0 * np.asarray(torque_axis, float)  # the child turns about +torque_axis
    w.set_joint_torques(c, tau)
    w.step(int(round(seconds / DT)))
    return w.joint_angles(c)[j]


# ODE's joint semantics on Bullet: not only does a stop hold (the conformance suite checks that on every engine),
# the pose where a driven joint comes to rest is ODE's
@pytest.mark.parametrize("joint,axis,expected", [
    ("lKnee", (1, 0, 0), (2.5, 0, 0)),
    ("lKnee", (-1, 0, 0), (0.0, 0, 0)),
    ("rElbow", (0, 1, 0), (-2.7, 0, 0)),       # the elbow axis is -y
    # docs/controller.md, Q1: a torque about the foot's z ends with the foot turned about both ankle axes, as in ODE
    ("lAnkle", (0, 0, 1), (-0.75, 0.75, 0)),
    ("lAnkle", (0, 0, -1), (-0.75, 0.75, 0)),
])
def test_hard_stops_end_where_ode_ends(joint, axis, expected):
    a = _driven("bullet", joint, axis)
    assert np.allclose(a, expected, atol=2e-3), f"{joint}: {a}"


# the nine styles on this engine are tested with every other engine in tests/test_walking.py
