"""Drake's MultibodyPlant as a locotest engine written in Python (``World("drake")``).

The PyPI ``drake`` wheel ships pydrake and libdrake.so but no C++ headers, so this adapter is written in
Python and registered through :func:`locotest.register_engine` when ``import locotest`` finds pydrake
(pydrake itself is imported only when a drake world is made). docs/engines.md, ## drake, gives the reasons
for every default.

The character is one discrete MultibodyPlant model per character: one rigid body per character body with its
frame at the centre of mass (the principal inertias of the character file in that frame), a
QuaternionFloatingJoint root, hinges as RevoluteJoints and ankles as UniversalJoints in the original's axis
order (Drake's universal joint turns about F's x, then M's y: x is the first axis of the original's product),
ball joints as BallRpyJoints whose yaw, pitch and roll axes are swing1, swing2 and twist, so that their
coordinates are the original's Euler-motor angles and their singularity (pitch +-pi/2) is the Euler motor's.
Hinge and universal stops are Drake position limits (SAP: a near-rigid constraint; TAMSI: a penalty); the
ball joints' soft stops are applied as torques by :mod:`locotest.soft_stops`. Joint torques become
generalized forces (+tau on the parent, -tau on the child does the work -tau . w_rel, so it acts on the
joint's own coordinates only: Q = -U^T tau with U the joint's world axes).

Contact: the ground is a half-space, terrain boxes and planes are static geometry; a character's geometry
touches the ground and terrain only (and, in a shared world, other characters). Drake's point contact gives one
point per pair of geometries, where ODE's box-plane test gives the box's penetrating corners: a character box is
therefore eight corner spheres of 1 mm (the box itself in the hydroelastic model). Stiffness, dissipation and
friction follow the character file's ODE figures (see ``_material``).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .soft_stops import SoftBallStops, cardan_basis, coordinate_limits, xyz_angles

__all__ = ["DrakeEngine", "OPTIONS", "register_drake", "drake_version"]

OPTIONS = [
    {"name": "gravity", "type": "number", "default": -9.8, "min": -1000.0, "max": 1000.0,
     "doc": "vertical gravity (m/s^2), the original's"},
    {"name": "discrete_contact_approximation", "type": "word", "default": "lagged",
     "choices": ["sap", "tamsi", "similar", "lagged"],
     "doc": "Drake's discrete contact solver; lagged, Drake's default: convex (SAP's solver, joint limits as "
            "constraints) without sap's lift-off of a sliding body"},
    {"name": "contact_model", "type": "word", "default": "point",
     "choices": ["point", "hydroelastic", "hydroelastic_with_fallback"],
     "doc": "point contact (boxes as their corners, like ODE's box-plane test) or hydroelastic (compliant shapes)"},
    {"name": "stiffness", "type": "number", "default": 0.0, "min": 0.0, "max": 1e12,
     "doc": "N/m per contact point; 0: the character file's ODE spring ERP / (dt CFM)"},
    {"name": "relaxation_time", "type": "number", "default": -1.0, "min": -1.0, "max": 10.0,
     "doc": "s, SAP's linear dissipation (c / k); -1: ODE's damper over its spring, (1 - ERP) dt / ERP"},
    {"name": "hunt_crossley_dissipation", "type": "number", "default": -1.0, "min": -1.0, "max": 1e6,
     "doc": "s/m, for tamsi, similar and lagged; -1: ODE's damper matched at 1 mm depth, c / (k 1 mm)"},
    {"name": "friction_scale", "type": "number", "default": 1.0, "min": 0.0, "max": 100.0,
     "doc": "times the original's friction (the smaller of the body's and the ground's)"},
    {"name": "stiction_tolerance", "type": "number", "default": 1e-4, "min": 1e-8, "max": 1.0,
     "doc": "m/s, the slip speed of TAMSI's regularized friction (Drake's default)"},
    {"name": "hydroelastic_modulus", "type": "number", "default": 1e7, "min": 1e3, "max": 1e12,
     "doc": "Pa, of the character's and the ground's compliant hydroelastic geometry"},
]

_APPROX = {"sap": "kSap", "tamsi": "kTamsi", "similar": "kSimilar", "lagged": "kLagged"}
_MODEL = {"point": "kPoint", "hydroelastic": "kHydroelastic", "hydroelastic_with_fallback": "kHydroelasticWithFallback"}
_CORNER_RADIUS = 1e-3  # m: a box corner as a sphere in the point model (its centre 1 mm inside the corner)
_RECHART = 1.2  # rad: a ball joint's pitch beyond which its chart is renewed (the singularity is at pi/2)
_HC_DEPTH = 1e-3  # m: the depth at which Hunt-Crossley's k x d xdot matches ODE's damper c xdot
_EMPTY = np.zeros((0, 7))


def drake_version() -> str:
    from importlib.metadata import version
    return version("drake")


def _diverged(msg: str) -> Exception:
    from . import SimulationDivergedError
    return SimulationDivergedError(msg)


# ---- quaternions (w, x, y, z; body to world) -------------------------------------------------------------

def _qmat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=-2)


def _quat_of(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4), w >= 0, of rotation matrices (n, 3, 3) (Shepperd's method: of the four
    formulas, the one with the largest pivot; the first, from the trace, alone where it is well conditioned)."""
    R = np.asarray(R)
    t = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    if t.min() > 0.0:  # w > 1/2 everywhere: the trace formula is accurate
        s = 2.0 * np.sqrt(1.0 + t)
        q = np.empty((len(t), 4))
        q[:, 0] = 0.25 * s
        q[:, 1] = (R[:, 2, 1] - R[:, 1, 2]) / s
        q[:, 2] = (R[:, 0, 2] - R[:, 2, 0]) / s
        q[:, 3] = (R[:, 1, 0] - R[:, 0, 1]) / s
        return q
    r00, r11, r22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    piv = np.stack([1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22], axis=1)
    c = piv.argmax(axis=1)
    s = 2.0 * np.sqrt(np.maximum(piv[np.arange(len(c)), c], 1e-300))
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    q4 = 0.25 * s
    cand = np.stack([np.stack([q4, d21 / s, d02 / s, d10 / s], axis=1),
                     np.stack([d21 / s, q4, s01 / s, s02 / s], axis=1),
                     np.stack([d02 / s, s01 / s, q4, s12 / s], axis=1),
                     np.stack([d10 / s, s02 / s, s12 / s, q4], axis=1)], axis=1)
    q = cand[np.arange(len(c)), c]
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


def _rot(angle: float, axis: np.ndarray) -> np.ndarray:
    """Rotation matrix of angle about the unit axis (Rodrigues)."""
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


def _frame_from_z(n: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is the unit vector n (a half-space's pose)."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    t = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(t, n)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(n, x), n], axis=-1)


def _vec(v) -> np.ndarray:
    return np.asarray(v, dtype=float)


# ---- the joints' frames --------------------------------------------------------------------------------

def _joint_frame(joint: dict, quirks: dict) -> np.ndarray:
    """R_PF (= R_CM: the character is built in its identity pose, every frame world-aligned) of a joint."""
    if joint["type"] == "hinge":
        return np.eye(3)
    if joint["type"] == "universal":
        a, b = _vec(joint["axis_a"]), _vec(joint["axis_b"])
        # Drake: R_FM = Rx(q0) Ry(q1); the original (quirk): Q(beta, b) Q(alpha, a), else Q(alpha, a) Q(beta, b)
        x, y = (b, a) if quirks["universal_axes_reversed"] else (a, b)
        return np.stack([x, y, np.cross(x, y)], axis=-1)
    # ball: Drake's R_FM = Rz(yaw) Ry(pitch) Rx(roll), intrinsic z, y, x, singular at pitch = +-pi/2. The
    # middle axis y is the motor axis of the narrowest stop range (the hips' twist, +-1 rad, where the Euler
    # motor's own middle axis swing2 allows 1.9 rad, past the singularity); on a tie the Euler motor's order
    # (swing1, swing2, twist), whose singularity is the original's
    return _ball_frame(joint)


def _ball_frame(joint: dict) -> np.ndarray:
    s1, s2 = _vec(joint["swing1"]), _vec(joint["swing2"])
    axes = [s1, s2, -np.cross(s1, s2)]  # swing1, swing2, twist (= -(swing1 x swing2))
    lim = coordinate_limits(joint)
    width = np.minimum(lim[:, 1] - lim[:, 0], 2 * math.pi)
    middle = 1 if width[1] <= width.min() else int(np.argmin(width))
    first = 0 if middle != 0 else 1
    y, z = axes[middle], axes[first]
    return np.stack([np.cross(y, z), y, z], axis=-1)


def _relative_coordinates(joint: dict, quirks: dict, R_rel: np.ndarray) -> np.ndarray:
    """Drake's position coordinates of a joint from the child's rotation in the parent, R_rel = R_P^T R_C."""
    if joint["type"] == "hinge":
        a = _vec(joint["axis"])
        # the angle about a of the rotation (its quaternion's part along a)
        q = _quat_of(R_rel[None])[0]
        return np.array([2.0 * math.atan2(float(q[1:] @ a), q[0])])
    if joint["type"] == "universal":
        a, b = _vec(joint["axis_a"]), _vec(joint["axis_b"])
        x, y = (b, a) if quirks["universal_axes_reversed"] else (a, b)
        B = cardan_basis(x, y)
        e = xyz_angles(B.T @ R_rel @ B)
        return e[:2].copy()
    # ball: roll, pitch, yaw of R_FM = F^T R_rel F = Rz(yaw) Ry(pitch) Rx(roll), Drake's positions in that order
    F = _joint_frame(joint, quirks)
    r = F.T @ R_rel @ F
    return np.array([math.atan2(r[2, 1], r[2, 2]), math.asin(max(-1.0, min(1.0, -r[2, 0]))), math.atan2(r[1, 0], r[0, 0])])


def _rpy(r: np.ndarray) -> np.ndarray:
    """Drake's BallRpyJoint positions (roll, pitch, yaw) of R_FM = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array([math.atan2(r[2, 1], r[2, 2]), math.asin(max(-1.0, min(1.0, -r[2, 0]))), math.atan2(r[1, 0], r[0, 0])])


class _Pair:
    """A universal joint's two RevoluteJoints (Drake numbers coordinates by tree level: not consecutive)."""

    def __init__(self, j0, j1):
        self.j0, self.j1 = j0, j1

    def q_index(self) -> np.ndarray:
        return np.array([self.j0.position_start(), self.j1.position_start()])

    def v_index(self) -> np.ndarray:
        return np.array([self.j0.velocity_start(), self.j1.velocity_start()])

    def num_velocities(self) -> int:
        return 2


def _q_index(joint) -> np.ndarray:
    if isinstance(joint, _Pair):
        return joint.q_index()
    return np.arange(joint.position_start(), joint.position_start() + joint.num_positions())


def _v_index(joint) -> np.ndarray:
    if isinstance(joint, _Pair):
        return joint.v_index()
    return np.arange(joint.velocity_start(), joint.velocity_start() + joint.num_velocities())


class _Character:
    def __init__(self, model: dict):
        self.model = model
        self.n = len(model["bodies"])
        self.root = int(model["root"])
        self.fixed = False
        self.parent = np.array([j["parent"] for j in model["joints"]], dtype=np.intp)
        self.child = np.array([j["child"] for j in model["joints"]], dtype=np.intp)
        self.balls = [j for j, jt in enumerate(model["joints"]) if jt["type"] == "ball"]
        self.stops = SoftBallStops([model["joints"][j] for j in self.balls])
        self.state = np.zeros((self.n, 13))  # the bodies' states after the last step or set
        self.tau = np.zeros((len(model["joints"]), 3))  # joint torques for the next step, world frame
        self.wrench = np.zeros((self.n, 6))  # pushes for the next step: torque, force at the CM, world frame
        self.R = np.tile(np.eye(3), (self.n, 1, 1))
        self.contacts = _EMPTY
        self.bodies: list = []  # Drake bodies per character body
        self.joints: list = []  # Drake joints per character joint
        self.root_joint = None
        # R_PF of each joint's frame on the parent and R_CM of its frame on the child: the same rotation (every
        # frame is world-aligned in the identity pose) until a ball joint is re-charted (DrakeEngine._recharted)
        self.child_frames = [_joint_frame(jt, model["quirks"]) for jt in model["joints"]]
        self.frames = [f.copy() for f in self.child_frames]


class DrakeEngine:
    """Drake's discrete MultibodyPlant behind locotest's engine interface (see :class:`locotest.PythonEngine`).

    Every character lives in one plant, built again when a character is added, a root is fixed or freed, or
    the step changes (a discrete plant's step is fixed when it is built); the states are carried over.
    """

    def __init__(self, options: dict | None = None):
        o = {d["name"]: d["default"] for d in OPTIONS}
        o.update(options or {})
        self._o = o
        self._dt = 0.0005
        self._chars: list[_Character] = []
        self._terrain: dict = {"ground_height": 0.0, "boxes": [], "planes": []}
        self._plant = None
        self._unusable = ""
        self._record: list | None = None  # the generalized forces of each step, while recording (bench)
        self._record_start = None
        self.recharts = 0  # how often a ball joint's chart was renewed (_recharted)

    # ---- the interface ----------------------------------------------------------------------------------

    def options(self) -> dict:
        return dict(self._o)

    def set_terrain(self, terrain: dict) -> None:
        if self._chars:
            raise RuntimeError("drake: set_terrain after the first character")
        self._terrain = {"ground_height": float(terrain["ground_height"]), "boxes": list(terrain["boxes"]),
                         "planes": list(terrain["planes"])}

    def add_character(self, model: dict, pose: np.ndarray) -> int:
        self._check_usable()
        pose = np.array(pose, dtype=float)
        if pose.shape != (len(model["bodies"]), 13):
            raise ValueError(f"add_character: pose must be (n_bodies, 13) = ({len(model['bodies'])}, 13), "
                             f"got {pose.shape}")
        ch = _Character(model)
        self._chars.append(ch)
        states = [c.state.copy() for c in self._chars[:-1]] + [pose]
        try:
            self._build(states)
        except Exception:
            self._chars.pop()
            if self._chars:
                self._build([c.state.copy() for c in self._chars])
            raise
        return len(self._chars) - 1

    def fix_root(self, character: int, fixed: bool) -> None:
        self._check_usable()
        ch = self._at(character)
        if ch.fixed == bool(fixed):
            return
        states = [c.state.copy() for c in self._chars]
        ch.fixed = bool(fixed)
        states[character][ch.root, 7:13] = 0.0  # a held root stands still, like ODE's fixed joint
        self._build(states)

    def set_bodies(self, character: int, states: np.ndarray) -> None:
        self._check_usable()
        ch = self._at(character)
        states = np.asarray(states, dtype=float)
        if states.shape != (ch.n, 13):
            raise ValueError(f"set_bodies: states must be ({ch.n}, 13), got {states.shape}")
        if ch.fixed and np.abs(states[ch.root, 0:7] - ch.state[ch.root, 0:7]).max() > 0:
            # a welded root moves only with a new plant
            all_states = [c.state.copy() for c in self._chars]
            all_states[character] = states
            self._build(all_states)
            return
        self._write_state(ch, states)
        self._read_all()

    def read_bodies(self, character: int, out: np.ndarray) -> None:
        out[:] = self._at(character).state

    def add_joint_torques(self, character: int, torques: np.ndarray) -> None:
        # kept in the world frame until the step turns them into generalized forces (_generalized_forces)
        self._at(character).tau += torques

    def add_body_wrench(self, character: int, body: int, force: Sequence[float], torque: Sequence[float]) -> None:
        ch = self._at(character)
        if not 0 <= body < ch.n:
            raise IndexError(f"body index {body} out of range: the character has {ch.n} bodies")
        ch.wrench[body, 0:3] += _vec(torque)
        ch.wrench[body, 3:6] += _vec(force)

    def _generalized_forces(self) -> None:
        """The joint torques and pushes of the step, and the ball joints' soft stops, as generalized forces."""
        Q = self._Q
        for ch in self._chars:
            tau = ch.tau
            if tau.any():
                # -tau . w_rel with w_rel = U v_joint: Q = -U^T tau on the joint's coordinates; one row per
                # coordinate: its world axis (the local axis of the body that carries it, turned by that body)
                axes = np.einsum("nij,nj->ni", ch.R[ch.dof_body], ch.dof_local)
                Q[ch.dof_index] -= np.einsum("ni,ni->n", axes, tau[ch.dof_joint])
                tau[:] = 0.0
            if ch.wrench.any():
                for body in np.flatnonzero(np.abs(ch.wrench).sum(axis=1) > 0):
                    # a force at the CM (the body origin) and a torque: J^T [torque; force], world frame
                    J = self._plant.CalcJacobianSpatialVelocity(self._ctx, self._kv, ch.bodies[body].body_frame(),
                                                                np.zeros(3), self._world_frame, self._world_frame)
                    Q += J.T @ ch.wrench[body]
                ch.wrench[:] = 0.0

    def step(self, dt: float) -> None:
        if self._unusable:
            self._check_usable()
        if dt != self._dt:
            if not (dt > 0 and math.isfinite(dt)):
                raise ValueError(f"step: dt must be > 0 and finite, got {dt}")
            self._dt = dt
            self._build([c.state.copy() for c in self._chars])
        self._recharted()
        self._generalized_forces()
        self._apply_soft_stops(dt)
        plant, ctx = self._plant, self._ctx
        self._force_port.FixValue(ctx, self._Q)
        if self._record is not None:
            if self._record_start is None:
                self._record_start = (plant.GetPositions(ctx), plant.GetVelocities(ctx))
            self._record.append(self._Q.copy())
        try:
            update = plant.EvalUniquePeriodicDiscreteUpdate(ctx)
            results = self._contact_port.Eval(ctx)  # the forces of this step (sampled output ports are off)
            ctx.SetDiscreteState(update)
        except RuntimeError as e:
            self._unusable = f"Drake failed to step: {e}"
            raise _diverged(self._unusable) from e
        self._dctx.SetTime(self._dctx.get_time() + dt)
        self._Q[:] = 0.0
        self._read_contacts(results)
        self._read_all()

    def contacts(self, character: int) -> np.ndarray:
        return self._at(character).contacts

    def mass_properties(self, character: int):
        ch = self._at(character)
        m = np.array([b.default_mass() for b in ch.bodies])
        I = np.array([b.default_rotational_inertia().get_moments() for b in ch.bodies])
        return m, I

    def degrees_of_freedom(self, character: int) -> int:
        ch = self._at(character)
        n = sum(j.num_velocities() for j in ch.joints)
        return n + (0 if ch.fixed else 6)

    # ---- the plant ----------------------------------------------------------------------------------------

    def _material(self, body: dict | None, ground: dict):
        """Proximity properties of a body's geometry (None: the ground's and the terrain's)."""
        from pydrake.geometry import (AddCompliantHydroelasticProperties, AddContactMaterial, AddRigidHydroelasticProperties,
                                      ProximityProperties)
        from pydrake.multibody.plant import CoulombFriction
        o, dt = self._o, self._dt
        src = ground if body is None else body
        # ODE's contact of the original: a spring k = ERP / (dt CFM) and a damper c = (1 - ERP) / CFM per
        # contact point. Drake combines two geometries' stiffnesses in series and their dissipations weighted
        # by stiffness: each side gets 2k and the same dissipation, so a pair gets k and it
        k = float(o["stiffness"]) or src["soft_erp"] / (dt * src["soft_cfm"])
        c = (1.0 - src["soft_erp"]) / src["soft_cfm"] if not o["stiffness"] else 0.0
        tau = float(o["relaxation_time"]) if o["relaxation_time"] >= 0 else (
            c / k if c else (1.0 - src["soft_erp"]) * dt / src["soft_erp"])
        hc = float(o["hunt_crossley_dissipation"]) if o["hunt_crossley_dissipation"] >= 0 else tau / _HC_DEPTH
        # friction: the original takes the smaller of the body's and the ground's; Drake combines two
        # coefficients as 2 mu1 mu2 / (mu1 + mu2): the body's side gets the mu that makes the pair's the minimum
        mu_g = float(ground["friction"]) * o["friction_scale"]
        if body is None:
            mu = mu_g
        else:
            m = min(float(body["friction"]), float(ground["friction"])) * o["friction_scale"]
            mu = m * mu_g / (2 * mu_g - m) if mu_g > 0 else 0.0
        p = ProximityProperties()
        AddContactMaterial(dissipation=hc, point_stiffness=2.0 * k, friction=CoulombFriction(mu, mu), properties=p)
        p.AddProperty("material", "relaxation_time", tau)
        if o["contact_model"] != "point":
            if body is None:
                # Drake refuses contact between two compliant geometries one of which is a half-space: the
                # ground and the terrain are rigid, the character compliant
                AddRigidHydroelasticProperties(resolution_hint=0.02, properties=p)
            else:
                AddCompliantHydroelasticProperties(resolution_hint=0.02,
                                                   hydroelastic_modulus=float(o["hydroelastic_modulus"]), properties=p)
        return p

    def _build(self, states: list[np.ndarray]) -> None:
        from pydrake.geometry import Box, Capsule, CollisionFilterDeclaration, GeometrySet, HalfSpace, Sphere
        from pydrake.math import RigidTransform, RotationMatrix
        from pydrake.multibody.plant import (AddMultibodyPlantSceneGraph, ContactModel, DiscreteContactApproximation)
        from pydrake.multibody.tree import (BallRpyJoint, FixedOffsetFrame, QuaternionFloatingJoint, RevoluteJoint,
                                            RotationalInertia, SpatialInertia, UniversalJoint)
        from pydrake.systems.framework import DiagramBuilder
        import logging
        # Drake warns that a rigid half-space takes no deformable contact; there is no deformable body here
        logging.getLogger("drake").setLevel(logging.ERROR)
        o = self._o
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, self._dt)
        plant.set_discrete_contact_approximation(getattr(DiscreteContactApproximation, _APPROX[o["discrete_contact_approximation"]]))
        plant.set_contact_model(getattr(ContactModel, _MODEL[o["contact_model"]]))
        plant.set_stiction_tolerance(float(o["stiction_tolerance"]))
        plant.SetUseSampledOutputPorts(False)
        plant.mutable_gravity_field().set_gravity_vector([0.0, float(o["gravity"]), 0.0])
        ground = self._chars[0].model["ground"]
        world = plant.world_body()
        gprops = lambda: self._material(None, ground)  # noqa: E731
        # the ground: a half-space below y = ground_height (Drake's half-space lies below its frame's z = 0)
        plant.RegisterCollisionGeometry(world, RigidTransform(RotationMatrix(_frame_from_z([0, 1.0, 0])),
                                                              [0.0, self._terrain["ground_height"], 0.0]),
                                        HalfSpace(), "ground", gprops())
        for i, b in enumerate(self._terrain["boxes"]):
            q = _vec(b["orientation"])
            R = _qmat(q / np.linalg.norm(q))
            plant.RegisterCollisionGeometry(world, RigidTransform(RotationMatrix(R), _vec(b["center"])),
                                            Box(*[float(s) for s in b["size"]]), f"terrain_box{i}", gprops())
        for i, p in enumerate(self._terrain["planes"]):
            plant.RegisterCollisionGeometry(world, RigidTransform(RotationMatrix(_frame_from_z(p["normal"])), _vec(p["point"])),
                                            HalfSpace(), f"terrain_plane{i}", gprops())
        self._body_of: dict[int, tuple[int, int]] = {}  # Drake body index -> (character, body)
        char_geoms = []
        for ci, ch in enumerate(self._chars):
            cm = ch.model
            inst = plant.AddModelInstance(f"c{ci}")
            ch.bodies, geoms = [], []
            for i, bd in enumerate(cm["bodies"]):
                M = SpatialInertia.MakeFromCentralInertia(float(bd["mass"]), np.zeros(3),
                                                          RotationalInertia(*[float(v) for v in bd["inertia"]]))
                body = plant.AddRigidBody(f"c{ci}/{bd['name']}", inst, M)
                ch.bodies.append(body)
                self._body_of[int(body.index())] = (ci, i)
                props = self._material(bd, cm["ground"])
                for k, sh in enumerate(bd["shapes"]):
                    name = f"c{ci}/{bd['name']}/{k}"
                    if sh["type"] == "box":
                        size = _vec(sh["size"])
                        if o["contact_model"] == "point":
                            # ODE's box-plane test returns the penetrating corners: eight corner spheres
                            r = _CORNER_RADIUS
                            for n_c, sgn in enumerate(np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T):
                                p = _vec(sh["center"]) + sgn * (0.5 * size - r)
                                geoms.append(plant.RegisterCollisionGeometry(
                                    body, RigidTransform(p), Sphere(r), f"{name}/corner{n_c}", props))
                        else:
                            geoms.append(plant.RegisterCollisionGeometry(
                                body, RigidTransform(_vec(sh["center"])), Box(*size), name, props))
                    elif sh["type"] == "sphere":
                        geoms.append(plant.RegisterCollisionGeometry(
                            body, RigidTransform(_vec(sh["center"])), Sphere(float(sh["radius"])), name, props))
                    elif sh["type"] == "capsule":
                        p1, p2 = _vec(sh["p1"]), _vec(sh["p2"])
                        axis = p2 - p1
                        length = float(np.linalg.norm(axis))
                        R = _frame_from_z(axis if length > 0 else [0, 0, 1.0])
                        geoms.append(plant.RegisterCollisionGeometry(
                            body, RigidTransform(RotationMatrix(R), 0.5 * (p1 + p2)),
                            Capsule(float(sh["radius"]), length), name, props))
                    else:
                        raise ValueError(f"body '{bd['name']}': shape type {sh['type']!r} is not capsule, box or sphere")
            char_geoms.append(geoms)
            root = ch.bodies[ch.root]
            if ch.fixed:
                rs = states[ci][ch.root]
                q = rs[3:7] / np.linalg.norm(rs[3:7])
                plant.WeldFrames(plant.world_frame(), root.body_frame(),
                                 RigidTransform(RotationMatrix(_qmat(q)), rs[0:3]))
                ch.root_joint = None
            else:
                ch.root_joint = plant.AddJoint(QuaternionFloatingJoint(f"c{ci}/root", plant.world_frame(), root.body_frame()))
            ch.joints = []
            for j, jt in enumerate(cm["joints"]):
                P, C = ch.bodies[jt["parent"]], ch.bodies[jt["child"]]
                F = plant.AddFrame(FixedOffsetFrame(f"c{ci}/{jt['name']}/F", P.body_frame(),
                                                    RigidTransform(RotationMatrix(ch.frames[j]), _vec(jt["anchor_parent"]))))
                Mf = plant.AddFrame(FixedOffsetFrame(f"c{ci}/{jt['name']}/M", C.body_frame(),
                                                     RigidTransform(RotationMatrix(ch.child_frames[j]),
                                                                    _vec(jt["anchor_child"]))))
                name = f"c{ci}/{jt['name']}"
                lim = coordinate_limits(jt)
                if jt["type"] == "hinge":
                    lo, hi = lim[0]
                    if lo <= -math.pi and hi >= math.pi:
                        lo, hi = -np.inf, np.inf
                    joint = plant.AddJoint(RevoluteJoint(name, F, Mf, _vec(jt["axis"]), float(lo), float(hi), 0.0))
                elif jt["type"] == "universal":
                    # Drake's UniversalJoint takes no limits under SAP ("limits for joints with more than one
                    # degree of freedom are not supported"): two RevoluteJoints through a massless cross, about
                    # F's x, then the cross's y (M's y), which is the same rotation Rx(q0) Ry(q1)
                    order = [1, 0] if cm["quirks"]["universal_axes_reversed"] else [0, 1]
                    cross = plant.AddRigidBody(f"{name}/cross", inst, SpatialInertia.Zero())
                    lims = []
                    for k in order:
                        lo, hi = lim[k]
                        lims.append((-np.inf, np.inf) if lo <= -math.pi and hi >= math.pi else (float(lo), float(hi)))
                    j0 = plant.AddJoint(RevoluteJoint(f"{name}/0", F, cross.body_frame(), [1.0, 0, 0], *lims[0], 0.0))
                    j1 = plant.AddJoint(RevoluteJoint(f"{name}/1", cross.body_frame(), Mf, [0, 1.0, 0], *lims[1], 0.0))
                    joint = _Pair(j0, j1)
                else:
                    # the stops act as ODE's Euler-motor stops do, as torques (soft_stops)
                    joint = plant.AddJoint(BallRpyJoint(name, F, Mf, 0.0))
                ch.joints.append(joint)
        plant.Finalize()
        # contact with the ground and terrain only: no pair within one character
        filt = scene_graph.collision_filter_manager()
        for geoms in char_geoms:
            filt.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geoms)))
        diagram = builder.Build()
        dctx = diagram.CreateDefaultContext()
        self._diagram, self._dctx = diagram, dctx
        self._plant = plant
        self._ctx = plant.GetMyMutableContextFromRoot(dctx)
        self._kv = __import__("pydrake.multibody.tree", fromlist=["JacobianWrtVariable"]).JacobianWrtVariable.kV
        self._world_frame = plant.world_frame()
        self._force_port = plant.get_applied_generalized_force_input_port()
        self._contact_port = plant.get_contact_results_output_port()
        self._poses_port = plant.get_body_poses_output_port()
        self._vel_port = plant.get_body_spatial_velocities_output_port()
        self._Q = np.zeros(plant.num_velocities())
        if self._record is not None:
            self.start_recording()  # a new plant: the recording starts over
        self._force_port.FixValue(self._ctx, self._Q)
        self._nq = plant.num_positions()
        for ch in self._chars:
            ch.pitch_index = np.array([ch.joints[j].position_start() + 1 for j in ch.balls], dtype=np.intp)
            self._make_dof_map(ch)
            ch.body_index = np.array([int(b.index()) for b in ch.bodies], dtype=np.intp)
        self._check_mass()
        for ch, st in zip(self._chars, states):
            self._write_state(ch, st)
        self._read_all()

    def _recharted(self) -> None:
        """Keeps every ball joint away from its BallRpyJoint singularity (pitch +-pi/2, where Drake stops with
        "reached a singularity"; the spine's stops of +-1.6 rad let a fall reach it): a ball joint whose pitch
        passes _RECHART rad gets a new frame on the parent, F = the joint's current orientation, so that its
        coordinates start again from 0, and the plant is built anew from the bodies' states (the motion goes on
        from the same state; the stops read the body orientations and do not change)."""
        q = None
        moved = False
        for ch in self._chars:
            if not ch.balls:
                continue
            q = self._plant.GetPositions(self._ctx) if q is None else q
            far = np.flatnonzero(np.abs(q[ch.pitch_index]) > _RECHART)
            for k in far:
                j = ch.balls[k]
                jt = ch.model["joints"][j]
                R_rel = ch.R[jt["parent"]].T @ ch.R[jt["child"]]
                # R_PF' = R_rel R_CM: at the current orientation, F' and M coincide
                ch.frames[j] = R_rel @ ch.child_frames[j]
                moved = True
        if moved:
            self.recharts += 1
            self._build([c.state.copy() for c in self._chars])

    def _make_dof_map(self, ch: _Character) -> None:
        """Per Drake coordinate of the character's joints: its velocity index, its joint, the body carrying its
        axis and the axis in that body (w_rel = sum of axis_k v_k, world frame)."""
        index, joint_of, body, local = [], [], [], []
        for j, jt in enumerate(ch.model["joints"]):
            vi = _v_index(ch.joints[j])
            p, c, F = int(jt["parent"]), int(jt["child"]), ch.frames[j]
            if jt["type"] == "hinge":
                rows = [(p, _vec(jt["axis"]))]
            elif jt["type"] == "universal":
                # w_FM = x_F q0' + (Rx(q0) y_F) q1'; the second axis is M's y, which the child carries
                rows = [(p, F[:, 0]), (c, F[:, 1])]
            else:
                # BallRpyJoint's velocities are w_FM expressed in F
                rows = [(p, F[:, 0]), (p, F[:, 1]), (p, F[:, 2])]
            for k, (bd, ax) in enumerate(rows):
                index.append(vi[k])
                joint_of.append(j)
                body.append(bd)
                local.append(ax)
        ch.dof_index = np.array(index, dtype=np.intp)
        ch.dof_joint = np.array(joint_of, dtype=np.intp)
        ch.dof_body = np.array(body, dtype=np.intp)
        ch.dof_local = np.array(local, dtype=float).reshape(-1, 3)
        # the ball joints' coordinates, three rows each in the order of ch.balls
        ball_rows = np.flatnonzero(np.isin(ch.dof_joint, ch.balls))
        ch.ball_rows = ball_rows
        ch.ball_of_row = np.searchsorted(np.array(ch.balls), ch.dof_joint[ball_rows]) if ch.balls else ball_rows

    def _check_mass(self) -> None:
        for ch in self._chars:
            m, I = self.mass_properties(self._chars.index(ch))
            mass = np.array([b["mass"] for b in ch.model["bodies"]])
            inertia = np.array([b["inertia"] for b in ch.model["bodies"]])
            if np.abs(m - mass).max() > 1e-9 * mass.max() or np.abs(I - inertia).max() > 1e-9 * inertia.max():
                raise RuntimeError("drake: the plant's mass properties differ from the character's")

    # ---- state ----------------------------------------------------------------------------------------------

    def _write_state(self, ch: _Character, states: np.ndarray) -> None:
        plant, ctx = self._plant, self._ctx
        q = plant.GetPositions(ctx)
        v = plant.GetVelocities(ctx)
        quats = states[:, 3:7] / np.linalg.norm(states[:, 3:7], axis=1, keepdims=True)
        R = _qmat(quats)
        r = states[ch.root]
        if ch.root_joint is not None:
            a, b = ch.root_joint.position_start(), ch.root_joint.velocity_start()
            q[a:a + 4] = quats[ch.root]
            q[a + 4:a + 7] = r[0:3]
            v[b:b + 3] = r[10:13]   # angular velocity in the world
            v[b + 3:b + 6] = r[7:10]  # the CM's (= the body origin's) velocity in the world
        cm = ch.model
        for j, jt in enumerate(cm["joints"]):
            joint = ch.joints[j]
            p, c = jt["parent"], jt["child"]
            R_rel = R[p].T @ R[c]
            if jt["type"] == "ball":
                coords = _rpy(ch.frames[j].T @ R_rel @ ch.child_frames[j])
            else:
                coords = _relative_coordinates(jt, cm["quirks"], R_rel)
            q[_q_index(joint)] = coords
            w_rel = states[c, 10:13] - states[p, 10:13]
            F = ch.frames[j]
            vi = _v_index(joint)
            if jt["type"] == "ball":
                v[vi] = (R[p] @ F).T @ w_rel
            elif jt["type"] == "hinge":
                v[vi] = float((R[p] @ _vec(jt["axis"])) @ w_rel)
            else:
                # w_rel = u0 q0' + u1 q1', u0 = R_P x_F, u1 = R_P Rx(q0) y_F; least squares keeps the reachable part
                u0 = R[p] @ F[:, 0]
                u1 = R[p] @ F @ _rot(coords[0], [1.0, 0, 0]) @ np.array([0, 1.0, 0])
                v[vi] = np.linalg.lstsq(np.stack([u0, u1], axis=1), w_rel, rcond=None)[0]
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise ValueError("set_bodies: the states are not finite")
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        ch.state[:, 3:7] = quats  # the hemisphere of each body's quaternion, as set

    def _read_all(self) -> None:
        X = np.array([x.GetAsMatrix34() for x in self._poses_port.Eval(self._ctx)])   # (bodies, 3, 4)
        V = np.array([v.get_coeffs() for v in self._vel_port.Eval(self._ctx)])        # (bodies, 6): w, v
        for ch in self._chars:
            s, bi = ch.state, ch.body_index
            ch.R[:] = X[bi, :, 0:3]
            s[:, 0:3] = X[bi, :, 3]
            # a rotation's quaternion has either sign; the hinge angles read from q_p* q_c depend on it, so each
            # body's quaternion stays in the hemisphere of the one last read or set (as the dart adapter)
            qn = _quat_of(ch.R)
            flip = np.einsum("ni,ni->n", qn, s[:, 3:7]) < 0
            qn[flip] *= -1.0
            s[:, 3:7] = qn
            s[:, 7:10] = V[bi, 3:6]
            s[:, 10:13] = V[bi, 0:3]
            if not np.isfinite(s).all():
                self._unusable = "Drake's state is not finite"
                raise _diverged(self._unusable)

    def _read_contacts(self, results) -> None:
        for ch in self._chars:
            ch.contacts = _EMPTY
        rows: list[list[float]] = [[] for _ in self._chars]
        body_of = self._body_of
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = body_of.get(int(info.bodyA_index())), body_of.get(int(info.bodyB_index()))
            if (a is None) == (b is None):
                continue  # between characters: not a ground contact
            f = info.contact_force()  # on B, world frame
            p = info.contact_point()
            if b is not None:
                rows[b[0]].append([b[1], *p, *f])
            else:
                rows[a[0]].append([a[1], *p, *(-f)])
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surf = info.contact_surface()
            ga, gb = surf.id_M(), surf.id_N()
            ia = self._geom_body(ga)
            ib = self._geom_body(gb)
            if (ia is None) == (ib is None):
                continue
            F = info.F_Ac_W()  # on the body of id_M, at the centroid
            f = np.asarray(F.translational())
            p = np.asarray(surf.centroid())
            if ia is not None:
                rows[ia[0]].append([ia[1], *p, *f])
            else:
                rows[ib[0]].append([ib[1], *p, *(-f)])
        for ch, r in zip(self._chars, rows):
            if r:
                ch.contacts = np.array(r)

    def _geom_body(self, gid):
        insp = self._scene_inspector()
        body = self._plant.GetBodyFromFrameId(insp.GetFrameId(gid))
        return self._body_of.get(int(body.index()))

    def _scene_inspector(self):
        sg = [s for s in self._diagram.GetSystems() if s.get_name() == "scene_graph"][0]
        return sg.model_inspector()

    def _apply_soft_stops(self, dt: float) -> None:
        for ch in self._chars:
            if not ch.balls:
                continue
            idx = ch.balls
            p, c = ch.parent[idx], ch.child[idx]
            w_rel = ch.state[c, 10:13] - ch.state[p, 10:13]
            tau = ch.stops.torques(ch.R[p], ch.R[c], w_rel, dt)
            if tau is None:
                continue
            # + on the child, - on the parent: the work +tau . w_rel; Q = U^T tau on the ball's coordinates
            r = ch.ball_rows
            axes = np.einsum("nij,nj->ni", ch.R[ch.dof_body[r]], ch.dof_local[r])
            self._Q[ch.dof_index[r]] += np.einsum("ni,ni->n", axes, tau[ch.ball_of_row])

    # ---- the bare library loop (locotest bench) ---------------------------------------------------------

    def start_recording(self) -> None:
        """Records every step's generalized forces from the next step on, for :meth:`bare_replay`."""
        self._record, self._record_start = [], None

    def bare_replay(self) -> tuple[float, bool]:
        """Steps the plant again over the recorded steps, from the state the recording began in, with the
        recorded generalized forces and nothing else (no state read-out, no contact results): pydrake's own
        loop, the floor of a step. Returns the seconds per step and whether it ends in the state the engine is
        in (the same motion); the recording starts over from here."""
        import time
        if not self._record:
            raise RuntimeError("bare_replay: nothing recorded (start_recording, then step)")
        plant, ctx, port = self._plant, self._ctx, self._force_port
        q_end, v_end = plant.GetPositions(ctx), plant.GetVelocities(ctx)
        q0, v0 = self._record_start
        plant.SetPositions(ctx, q0)
        plant.SetVelocities(ctx, v0)
        forces = self._record
        t0 = time.perf_counter()
        for Q in forces:
            port.FixValue(ctx, Q)
            ctx.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(ctx))
        t = (time.perf_counter() - t0) / len(forces)
        same = bool(np.array_equal(plant.GetPositions(ctx), q_end) and np.array_equal(plant.GetVelocities(ctx), v_end))
        plant.SetPositions(ctx, q_end)
        plant.SetVelocities(ctx, v_end)
        self._force_port.FixValue(ctx, self._Q)
        self.start_recording()
        return t, same

    # ---- checks ---------------------------------------------------------------------------------------------

    def _check_usable(self) -> None:
        if self._unusable:
            raise RuntimeError(f"the drake engine is unusable after an earlier failure: {self._unusable}")

    def _at(self, character: int) -> _Character:
        if not 0 <= character < len(self._chars):
            raise IndexError(f"character id {character} out of range: {len(self._chars)} characters")
        return self._chars[character]


def register_drake(name: str = "drake", replace: bool = False, engine_class=DrakeEngine) -> str:
    """Registers the engine under ``name``; returns the name. locotest calls it at import when pydrake is present."""
    from .registry import register_engine
    register_engine(name, engine_class, options=OPTIONS, library=f"Drake {drake_version()} (pydrake)",
                    solver="MultibodyPlant, discrete (SAP by default), point contact, over pydrake",
                    replace=replace)
    return name
