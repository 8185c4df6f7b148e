"""The engine builds the character the file describes: masses, inertias, joints, the pose it was given."""
import numpy as np
import pytest

import locotest
from scenes import description, model_character  # noqa: F401 (a fixture)
from tolerances import tol

DOF = {"ball": 3, "universal": 2, "hinge": 1}
REFERENCE = "ode"  # sets body states verbatim, so its read-back is the pose the World asked for


def test_engine_reports_its_identity(engine):
    info = locotest.World(engine=engine).engine_info
    assert info["name"] == engine and info["precision"] == tol("precision", engine)
    assert info["library"] and info["solver"]


def test_mass_properties_are_the_description(engine, model_character):
    w = locotest.World(engine=engine)
    c = w.add_character(model_character)
    props = w.engine_mass_properties(c)
    assert props is not None, f"{engine} cannot report the mass properties it holds"
    mass, inertia = props
    d = {b["name"]: b for b in description(model_character)["bodies"]}
    names = w.body_names(c)
    rel = tol("mass_properties", engine)
    np.testing.assert_allclose(mass, [d[n]["mass"] for n in names], rtol=rel, atol=0)
    np.testing.assert_allclose(inertia, [d[n]["inertia"] for n in names], rtol=rel, atol=0)


def test_degrees_of_freedom_are_the_joints(engine, model_character):
    w = locotest.World(engine=engine)
    c = w.add_character(model_character)
    types = {j["name"]: j["type"] for j in description(model_character)["joints"]}
    assert w.joint_types(c) == [types[n] for n in w.joint_names(c)]
    dof = 6 + sum(DOF[t] for t in types.values())
    assert w.degrees_of_freedom(c) == dof
    w.fix_root(c)
    assert w.degrees_of_freedom(c) == dof - 6


def _heading_quat(h):
    return np.array([np.cos(h / 2), 0.0, np.sin(h / 2), 0.0])


def test_identity_pose_is_the_pose_given(engine, model_character):
    # every orientation is the heading, every body where the file puts it relative to the root, at rest
    position, heading = np.array([0.3, 1.2, -0.4]), 0.7
    w = locotest.World(engine=engine)
    c = w.add_character(model_character, start="identity", position=position, heading=heading)
    d = {b["name"]: np.array(b["position"]) for b in description(model_character)["bodies"]}
    names = w.body_names(c)
    root = d[names[w.root_body(c)]]
    ch, sh = np.cos(heading), np.sin(heading)
    Ry = np.array([[ch, 0, sh], [0, 1, 0], [-sh, 0, ch]])
    expected = np.array([position + Ry @ (d[n] - root) for n in names])
    t = tol("initial_pose", engine)
    assert np.abs(w.body_positions(c) - expected).max() < t
    dots = np.abs(w.body_orientations(c) @ _heading_quat(heading))
    assert np.abs(dots - 1).max() < t
    assert np.abs(w.body_linear_velocities(c)).max() < t and np.abs(w.body_angular_velocities(c)).max() < t
    assert np.abs(w.joint_angles(c)).max() < t


@pytest.mark.skipif(REFERENCE not in locotest.engines(), reason=f"needs {REFERENCE} as the reference")
def test_start_state_is_the_pose_given(engine):
    # bipv3's file holds a recorded walking state: joint rotations and rates, not body states
    kw = dict(start="default", position=(0.3, 1.2, -0.4), heading=0.7)
    ref = locotest.World(engine=REFERENCE)
    r = ref.add_character("bipv3", **kw)
    w = locotest.World(engine=engine)
    c = w.add_character("bipv3", **kw)
    t = tol("start_state_pose", engine)
    assert w.body_names(c) == ref.body_names(r) and w.joint_names(c) == ref.joint_names(r)
    assert np.abs(w.body_positions(c) - ref.body_positions(r)).max() < t
    assert np.abs(np.abs(np.sum(w.body_orientations(c) * ref.body_orientations(r), axis=1)) - 1).max() < t
    # the rates follow the rotations' rounding, amplified by the lever arms
    assert np.abs(w.body_linear_velocities(c) - ref.body_linear_velocities(r)).max() < 1e3 * t
    assert np.abs(w.joint_angles(c) - ref.joint_angles(r)).max() < t


def test_a_generated_character_has_instants_joint_limits(engine, tmp_path):
    # the generator keeps every limit of instant: the engine must report the same stops for both
    path = tmp_path / "short.json"
    locotest.make_character(path, height=1.2, thigh=1.3, foot_length=0.7)
    w = locotest.World(engine=engine)
    a, b = w.add_character("instant"), w.add_character(str(path), offset=(3, 0, 0))
    assert w.joint_names(a) == w.joint_names(b) and w.joint_types(a) == w.joint_types(b)
    np.testing.assert_array_equal(w.joint_limits(b), w.joint_limits(a))
