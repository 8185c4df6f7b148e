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


def test_reduced_model_matches_mujoco():
    """The same character in MuJoCo (World.to_mjcf), a random state with velocities: the reduced model's M,
    carried into MuJoCo's coordinates by the Jacobians, equals mj_fullM; and the body accelerations its M and C
    give under gravity alone equal MuJoCo's forward dynamics (constraints off), which checks C without
    depending on either model's coordinates."""
    mujoco = pytest.importorskip("mujoco")
    w = locotest.World("ode")
    c = w.add_character("instant")
    m = mujoco.MjModel.from_xml_string(w.to_mjcf(c, up="y"))
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in w.body_names(c)]
    rng = np.random.default_rng(3)
    d.qpos[:] = m.qpos0
    d.qpos[:3] = [0.0, 5.0, 0.0]
    q = rng.normal(size=4)
    d.qpos[3:7] = q / np.linalg.norm(q)
    d.qpos[7:] += rng.normal(scale=0.3, size=m.nq - 7)
    d.qvel[:] = rng.normal(size=m.nv)
    mujoco.mj_forward(m, d)
    mujoco.mj_rnePostConstraint(m, d)
    rows = []
    for b in ids:
        v = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v, 0)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.ximat[b])
        assert np.allclose(d.xipos[b], d.xpos[b], atol=1e-12)  # body frames at the CM, as locotest's
        rows.append(list(d.xipos[b]) + list(quat) + list(v[3:]) + list(v[:3]))
    r = _testing._reduced_dynamics(character_path("instant"), rows)
    M, J, C = np.asarray(r["M"]), np.asarray(r["J"]), np.asarray(r["C"])
    ours_J = np.concatenate(list(J))
    theirs_J = []
    for b in ids:
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBodyCom(m, d, jp, jr, b)
        theirs_J.append(np.vstack([jr, jp]))
    theirs_J = np.concatenate(theirs_J)
    T, *_ = np.linalg.lstsq(ours_J, theirs_J, rcond=None)  # their rates -> ours
    assert np.abs(ours_J @ T - theirs_J).max() < 1e-10
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    full -= np.diag(m.dof_armature)
    assert np.abs(T.T @ M @ T - full).max() <= 1e-9 * np.abs(full).max()
    qdd = np.linalg.solve(M, -C)
    bias = np.asarray(r["bias_acceleration"])
    for i, b in enumerate(ids):
        acc = np.zeros(6)
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, b, acc, 0)
        ours = J[i] @ qdd + bias[i]
        ours[3:] -= np.asarray(m.opt.gravity)  # MuJoCo's body accelerations are reported with gravity taken out
        assert np.abs(ours - acc).max() <= 1e-9 * np.abs(acc).max()
