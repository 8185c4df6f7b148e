"""The original's soft ball-joint stops as torques, in numpy: the Python twin of cpp/locotest/core/soft_stops.

ODE's ball joints carry an Euler motor whose stops are soft (ERP, CFM of the character file). An engine that has
no such motor applies them as torques: per Cardan coordinate phi_k of the joint (about swing1 in the parent,
swing2 after phi0, twist in the child), beyond a stop a torque k (stop - phi_k) - c rate_k with
k = ERP / (dt CFM), c = (1 - ERP) / CFM that pushes back and never pulls, along each angle's gradient (capped),
with the Cardan branch nearer the stops: the C++ adapters' defaults (stop_axes 'gradient', cardan_branch
'nearest'). Engines written in Python (``drake``) use it; examples/python_engine/mujoco_python.py does the same
arithmetic inline.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["SoftBallStops", "cardan_basis", "xyz_angles", "coordinate_limits"]

MAX_STOP_GAIN = 3.0  # cap on the stops' Cardan gradients (as the C++ adapters)


def cardan_basis(e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """The orthonormal right-handed basis (e1, e2, e1 x e2) as the columns of a matrix (batched)."""
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


def xyz_angles(r: np.ndarray) -> np.ndarray:
    """Intrinsic X-Y-Z angles of rotation matrices r (..., 3, 3) already expressed in their Cardan basis."""
    out = np.empty(r.shape[:-1])
    out[..., 0] = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    out[..., 1] = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    out[..., 2] = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return out


def coordinate_limits(joint: dict) -> np.ndarray:
    """(3, 2) ranges of a joint's coordinates: hinge (angle), universal (alpha about axis_a, beta about
    axis_b), ball (the Euler motor's angles phi0, phi1, phi2 as ``ball_stops`` bound them)."""
    lim = np.zeros((3, 2))
    if joint["type"] == "hinge":
        lim[0] = joint["limit"]
    elif joint["type"] == "universal":
        lim[0] = joint["limit_a"]
        lim[1] = joint["limit_b"]
    else:
        # ODE's Euler motor reads (-phi0, +phi1, -phi2): its stops (ball_stops) bound those
        s = joint["ball_stops"]
        lim[0] = (-s[0][1], -s[0][0])
        lim[1] = (s[1][0], s[1][1])
        lim[2] = (-s[2][1], -s[2][0])
    return lim


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.where(a > math.pi, a - 2 * math.pi, np.where(a <= -math.pi, a + 2 * math.pi, a))


class SoftBallStops:
    """The stops of a list of ball joints (dicts of ``character_model``), evaluated all at once."""

    def __init__(self, joints: list[dict]):
        self.n = len(joints)
        v = lambda k: np.array([j[k] for j in joints], dtype=float).reshape(self.n, 3)  # noqa: E731
        self.swing1, self.swing2, self.twist = v("swing1"), v("swing2"), v("twist")
        lim = np.array([coordinate_limits(j) for j in joints]).reshape(self.n, 3, 2)
        self.active = ~((lim[..., 0] <= -math.pi) & (lim[..., 1] >= math.pi))
        self.lo = np.where(self.active, lim[..., 0], -np.inf)
        self.hi = np.where(self.active, lim[..., 1], np.inf)
        self.erp = np.array([j["limit_erp"] for j in joints], dtype=float)
        self.cfm = np.array([j["limit_cfm"] for j in joints], dtype=float)
        self.basis = cardan_basis(self.swing1, self.swing2)  # (n, 3, 3)
        self.s1xs2 = np.cross(self.swing1, self.swing2)
        self.s1s2 = np.sum(self.swing1 * self.swing2, axis=1, keepdims=True)

    def _violation(self, p: np.ndarray) -> np.ndarray:
        return np.maximum(0.0, np.maximum(p - self.hi, self.lo - p)).sum(axis=1)

    def torques(self, Rp: np.ndarray, Rc: np.ndarray, w_rel: np.ndarray, dt: float) -> np.ndarray | None:
        """World-frame torques (n, 3), + on each child and - on its parent, from the parents' and children's
        rotations (n, 3, 3) and the children's angular velocities relative to the parents (n, 3), world frame;
        None when no stop is reached."""
        if self.n == 0:
            return None
        # the relative rotation Rp^T Rc in each joint's Cardan basis B: (Rp B)^T (Rc B)
        PB, CB = Rp @ self.basis, Rc @ self.basis
        phi = xyz_angles(PB.transpose(0, 2, 1) @ CB)
        phi[:, 2] *= -1.0  # swing1 x swing2 = -twist: the third angle is about -twist
        over = self._violation(phi)
        if not over.max() > 0:
            return None
        # the same rotation as (phi0 + pi, +-pi - phi1, phi2 + pi): past the Cardan singularity the principal
        # angles jump by pi, and a stop reading them would kick; take the branch nearer the stops
        alt = np.stack([_wrap(phi[:, 0] + math.pi), np.where(phi[:, 1] >= 0, math.pi, -math.pi) - phi[:, 1],
                        _wrap(phi[:, 2] + math.pi)], axis=1)
        over_alt = self._violation(alt)
        take = over_alt < over
        phi = np.where(take[:, None], alt, phi)
        over = np.where(take, over_alt, over)
        on = over > 0
        if not np.any(on):
            return None
        s1, s2 = self.swing1, self.swing2
        u0 = np.einsum("nij,nj->ni", Rp, s1)
        # swing2 turned by phi0 about swing1 (Rodrigues), then into the world by the parent
        c0, s0 = np.cos(phi[:, 0])[:, None], np.sin(phi[:, 0])[:, None]
        v1 = c0 * s2 + s0 * self.s1xs2 + (1 - c0) * s1 * self.s1s2
        u1 = np.einsum("nij,nj->ni", Rp, v1)
        u2 = np.einsum("nij,nj->ni", Rc, self.twist)
        U = np.stack([u0, u1, u2], axis=-1)  # columns u_k
        # w_rel = sum_k phi_k' u_k, so phi_k' = g_k . w_rel with g_k the rows of U^-1: a torque s_k g_k does
        # the work s_k phi_k', which keeps the stop springs conservative; near phi1 = +-pi/2 the gradients grow
        # like 1/cos(phi1): capped, so that the explicit spring stays stable
        g = U.transpose(0, 2, 1).copy()  # rows u_k where U is near singular
        ok = np.abs(np.linalg.det(U)) > 1e-9
        if np.any(ok):
            inv = np.linalg.inv(U[ok])
            norm = np.linalg.norm(inv, axis=2, keepdims=True)
            g[ok] = inv * np.minimum(1.0, MAX_STOP_GAIN / np.maximum(norm, 1e-300))
        kp = (self.erp / (dt * self.cfm))[:, None]
        kd = ((1 - self.erp) / self.cfm)[:, None]
        rate = np.einsum("nkj,nj->nk", g, w_rel)
        push_down = np.minimum(0.0, -kp * (phi - self.hi) - kd * rate)
        push_up = np.maximum(0.0, kp * (self.lo - phi) - kd * rate)
        mag = np.where(phi > self.hi, push_down, np.where(phi < self.lo, push_up, 0.0))
        mag = np.where(self.active & on[:, None], mag, 0.0)
        return np.einsum("nk,nkj->nj", mag, g)
