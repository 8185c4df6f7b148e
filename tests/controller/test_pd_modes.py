"""The controller's PD modes (docs/controller.md#pd-modes): "explicit" is the original (the golden and stored-hash
tests guard it), "stable" the stable PD over the reduced model, "engine" the engines' own drives. Short walks
only: the dt bounds and the game-rate table are runs (benchmarks/game_rates.py), not tests."""
import numpy as np
import pytest

import locotest
from locotest.experiments import walk_config
from locotest import _testing
from locotest.data import character_path


def test_unknown_mode_is_refused_naming_the_modes():
    w = locotest.World("ode")
    with pytest.raises(ValueError, match="explicit, stable, engine"):
        w.add_character("instant", controller="normal", pd="implicit")
    with pytest.raises(ValueError, match="explicit, stable, engine"):
        walk_config(pd="fast")


@pytest.mark.parametrize("engine", [e for e in locotest.engines() if not locotest.World(e).joint_drive])
def test_engine_mode_refused_where_the_engine_has_no_drive(engine):
    w = locotest.World(engine)
    with pytest.raises(ValueError, match=f"engine '{engine}' has no implicit joint drive"):
        w.add_character("instant", controller="normal", pd="engine")


def test_the_mode_is_kept_and_recorded():
    w = locotest.World("ode", dt=0.002)
    c = w.add_character("instant", controller="normal", pd="stable")
    rec = w.record(c)
    w.run(0.1)
    assert w.pd_mode(c) == "stable" and rec.metadata()["pd"] == "stable"
    w.reset()
    assert w.pd_mode(c) == "stable"


def _walk(pd, dt, seconds):
    w = locotest.World("ode", dt=dt)
    c = w.add_character("instant", controller="normal", pd=pd)
    r = w.run(seconds, stop_on_fall=True)
    return w, c, r


def test_stable_is_deterministic():
    a, _, _ = _walk("stable", 0.002, 0.5)
    b, _, _ = _walk("stable", 0.002, 0.5)
    assert a.state_hash() == b.state_hash()


def test_stable_converges_to_the_explicit_walk_as_dt_shrinks():
    # the first 0.3 s (before the first stance change, which a small difference could move by a step)
    gaps = []
    for dt in (0.0005, 0.00025, 0.000125):
        pos = [np.asarray(_walk(pd, dt, 0.3)[0].body_positions(0)) for pd in ("explicit", "stable")]
        gaps.append(np.abs(pos[0] - pos[1]).max())
    assert gaps[0] > gaps[1] > gaps[2], gaps
    assert gaps[2] < 0.2 * gaps[0], gaps  # about first order in dt


def test_stable_walks_where_the_explicit_controller_falls():
    # dt = 2 ms: above the explicit walk's bound on ode (1.6 ms in docs/results.md, Table 6)
    _, _, explicit = _walk("explicit", 0.002, 6.0)
    _, c, stable = _walk("stable", 0.002, 6.0)
    assert explicit.fell and not stable.fell


def _rotation(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_reduced_model_mass_matrix_and_gravity():
    """M is the kinetic energy's metric and C at rest the generalised weight, for a walking state."""
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    w.run(0.8)
    states = np.asarray(w.body_states(c))
    d = _testing._reduced_dynamics(character_path("instant"), states.tolist())
    M, J = np.asarray(d["M"]), np.asarray(d["J"])
    m, inertia = np.asarray(w.body_masses(c)), np.asarray(w.body_inertias(c))
    assert M.shape == (37, 37) and np.allclose(M, M.T, atol=0) and np.linalg.eigvalsh(M).min() > 0
    rng = np.random.default_rng(7)
    for _ in range(3):
        qd = rng.normal(size=M.shape[0])
        energy = 0.0
        for b, s in enumerate(states):
            R = _rotation(s[3:7])
            omega, v = J[b][:3] @ qd, J[b][3:] @ qd
            energy += 0.5 * m[b] * v @ v + 0.5 * omega @ R @ np.diag(inertia[b]) @ R.T @ omega
        assert abs(energy - 0.5 * qd @ M @ qd) <= 1e-12 * energy
    # the Jacobians reproduce the engine's body velocities from one set of rates (up to its joint drift)
    A = np.concatenate(list(J))
    y = np.concatenate([np.r_[s[10:13], s[7:10]] for s in states])
    qd, *_ = np.linalg.lstsq(A, y, rcond=None)
    assert np.linalg.norm(A @ qd - y) < 1e-3 * np.linalg.norm(y) + 5e-3
    rest = states.copy()
    rest[:, 7:] = 0
    d0 = _testing._reduced_dynamics(character_path("instant"), rest.tolist())
    J0 = np.asarray(d0["J"])
    weight = sum(J0[b][3:].T @ (m[b] * np.array([0.0, -9.8, 0.0])) for b in range(len(states)))
    assert np.allclose(np.asarray(d0["C"]), -weight, rtol=0, atol=1e-9 * np.abs(weight).max())
