"""The torque-sign check of the conformance suite: a joint torque tau acts +tau on the joint's parent and -tau
on its child (world frame), so the child turns relative to the parent about -tau.

``check_torque_sign(engine)`` returns None when the engine keeps the convention and a message saying which
joint turned the wrong way (or not at all) otherwise; the suite's test asserts it is None for every engine.
"""
from __future__ import annotations

import numpy as np

import locotest

# one joint of each type of the instant character: (joint, coordinate driven)
JOINTS = (("lKnee", 0), ("lHip", 0), ("lHip", 1), ("lAnkle", 0), ("lAnkle", 1))
TORQUE = 5.0     # N m, for STEPS steps of the World's dt, towards the middle of the coordinate's range
STEPS = 20
MIN_TURN = 1e-5  # rad: the right sign moves the driven coordinate by 1e-4 (hip) to 1e-1 (ankle) rad


def _axes(model: dict, joint: dict) -> list[np.ndarray]:
    """The world axis about which each coordinate of World.joint_angles turns the child, in the identity pose."""
    if joint["type"] == "hinge":
        return [np.asarray(joint["axis"], float)]
    if joint["type"] == "universal":
        return [np.asarray(joint["axis_a"], float), np.asarray(joint["axis_b"], float)]
    return [np.asarray(joint["swing1"], float), np.asarray(joint["swing2"], float), np.asarray(joint["twist"], float)]


def _angles_after(engine: str, joint: int, tau: np.ndarray | None, options: dict) -> np.ndarray:
    # in the air, root held, identity pose: only the torque (and gravity, the same in both runs) moves the leg
    w = locotest.World(engine, **options)
    c = w.add_character("instant", position=(0.0, 2.0, 0.0), start="identity")
    w.fix_root(c)
    n = len(w.joint_names(c))
    for _ in range(STEPS):
        torques = np.zeros((n, 3))
        if tau is not None:
            torques[joint] = tau
        w.set_joint_torques(c, torques)
        w.step(1)
    return w.joint_angles(c)[joint]


def check_torque_sign(engine: str, options: dict | None = None) -> str | None:
    """None if a joint torque turns the child about -tau relative to the parent on ``engine``, else what failed."""
    options = dict(options or {})
    model = locotest._core.character_model(str(locotest.character_path("instant")))
    names = [j["name"] for j in model["joints"]]
    w = locotest.World(engine, **options)
    limits = np.asarray(w.joint_limits(w.add_character("instant", start="identity")))
    failures = []
    for name, k in JOINTS:
        j = names.index(name)
        axis = _axes(model, model["joints"][j])[k]
        # turn towards the middle of the coordinate's range, away from a stop the identity pose may touch
        lo, hi = limits[j, k]
        towards = 1.0 if 0.5 * (lo + hi) >= 0 else -1.0
        tau = -towards * TORQUE * axis  # the child turns about -tau: coordinate k grows by `towards`
        moved = _angles_after(engine, j, tau, options)[k] - _angles_after(engine, j, None, options)[k]
        if not towards * moved > MIN_TURN:
            failures.append(f"{name} coordinate {k}: a torque {tau.round(3).tolist()} N m moved it by {moved:+.2e} rad "
                            f"in {STEPS} steps; expected at least {MIN_TURN:.0e} rad in the "
                            f"{'+' if towards > 0 else '-'} direction (+tau on the parent, -tau on the child)")
    if failures:
        return f"{engine}: " + "; ".join(failures)
    return None
