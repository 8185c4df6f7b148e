"""Every engine builds the same character in the same world."""
import numpy as np
import pytest

import locotest

REFERENCE = "ode" if "ode" in locotest.engines() else locotest.engines()[0]
# ball 3 x 7, universal 2 x 2, hinge 1 x 6, plus the free root
DOF = 6 + 21 + 4 + 6


@pytest.mark.parametrize("character", ["bipv3", "instant"])
def test_same_mass_inertia_and_joint_layout(engine, character):
    w = locotest.World(engine)
    c = w.add_character(character)
    props = w.engine_mass_properties(c)
    assert props is not None, f"{engine} cannot report its mass properties"
    mass, inertia = props
    assert np.allclose(mass, w.body_masses(c), rtol=0, atol=1e-9)
    assert np.allclose(inertia, w.body_inertias(c), rtol=1e-9, atol=1e-12)
    assert mass.sum() == pytest.approx({"bipv3": 70.4, "instant": 50.3982265762}[character], abs=1e-9)
    assert w.degrees_of_freedom(c) == DOF
    w.fix_root(c)
    assert w.degrees_of_freedom(c) == DOF - 6


@pytest.mark.parametrize("character,start,tol", [("instant", "default", 1e-9), ("bipv3", "identity", 1e-9),
                                                 ("bipv3", "default", 1e-6)])
def test_same_initial_pose(engine, character, start, tol):
    ref = locotest.World(REFERENCE)
    r = ref.add_character(character, start=start)
    w = locotest.World(engine)
    c = w.add_character(character, start=start)
    # bipv3's recorded state is a hair outside the reachable set of its knees and ankles (its figures are
    # rounded to 6 digits); a reduced-coordinate engine keeps only the reachable part, to about 1e-7
    assert np.abs(w.body_positions(c) - ref.body_positions(r)).max() < tol
    assert np.abs(np.abs(np.sum(w.body_orientations(c) * ref.body_orientations(r), axis=1)) - 1).max() < tol
    assert np.abs(w.body_linear_velocities(c) - ref.body_linear_velocities(r)).max() < 1e3 * tol
    assert w.joint_names(c) == ref.joint_names(r) and w.body_names(c) == ref.body_names(r)


def test_every_engine_reports_its_identity(engine):
    info = locotest.World(engine).engine_info
    assert info["name"] == engine and info["precision"] == "double"
    assert info["library"] and info["solver"]
