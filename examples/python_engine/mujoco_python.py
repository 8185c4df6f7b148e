"""MuJoCo through its Python package, as an engine written in Python (``World("mujoco-python")``).

It builds what the C++ ``mujoco`` adapter builds (cpp/locotest/engines/mujoco/mj_build.cc), from the
model dict a Python engine receives: one MuJoCo body per character body with its frame at the centre of
mass (so MuJoCo's body frame, inertial frame and the project's CM frame coincide), a free root joint,
hinge chains for hinges and universal joints (the universal axes in the order the character's quirk
gives), MuJoCo ball joints for ball joints with the original's soft Euler-motor stops applied as torques
(``ball_stops`` of the dict, the quirks applied), a ground plane, and contacts between a character and
the ground and, in a shared world, between characters (never within one). The solver settings default to the C++ adapter's: semi-implicit Euler, Newton, pyramidal
cone, 100 iterations, tolerance 1e-10; ODE's contact softness (ERP, CFM per body) becomes a MuJoCo
reference per unit ``contact_mass`` at the current step, as in the C++ adapter. Friction is the smaller of the
body's and the ground's; restitution has no MuJoCo counterpart and is left out, as the C++ adapter does.

It is a test of the Python engine interface as much as an engine. It does the C++ adapter's arithmetic in
the same order where the walk needs it (state read-out, contact forces), and the walks tested come out bit
for bit the same; that is observed, not promised: the test holds it to the same motion within a bound on the
study's distance (tests/conformance/test_python_engine.py).

It is an example, not part of the package: load the file and register it with :func:`register_mujoco_python`
(``locotest terrain --with-registered`` does so from the repository root; the tests through
``tests/helpers.py``)::

    import importlib.util
    spec = importlib.util.spec_from_file_location("mujoco_python", "examples/python_engine/mujoco_python.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.register_mujoco_python()     # World("mujoco-python") from here on
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import mujoco
import numpy as np

# the Cardan angles and coordinate ranges the drake engine uses too (the numpy twin of core/soft_stops)
from locotest.soft_stops import coordinate_limits as _coordinate_limits
from locotest.soft_stops import xyz_angles as _xyz_angles

__all__ = ["MujocoPythonEngine", "register_mujoco_python", "OPTIONS"]

# The options it declares (a few of the C++ adapter's, same defaults and ranges); docs/engines.md, ## mujoco,
# gives the reasons for the defaults.
OPTIONS = [
    {"name": "gravity", "type": "number", "default": -9.8, "min": -1000.0, "max": 1000.0,
     "doc": "vertical gravity (m/s^2), the original's"},
    {"name": "integrator", "type": "word", "default": "euler", "choices": ["euler", "implicit", "implicitfast", "rk4"],
     "doc": "semi-implicit Euler is ODE's dWorldStep integrator"},
    {"name": "solver", "type": "word", "default": "newton", "choices": ["newton", "cg", "pgs"],
     "doc": "Newton with a tight tolerance gets close to ODE's exact LCP"},
    {"name": "cone", "type": "word", "default": "pyramidal", "choices": ["pyramidal", "elliptic"],
     "doc": "friction cone; ODE's approximation-1 friction is a pyramid"},
    {"name": "iterations", "type": "integer", "default": 100, "min": 1, "max": 100000, "doc": "solver iterations"},
    {"name": "tolerance", "type": "number", "default": 1e-10, "min": 0.0, "max": 1.0,
     "doc": "solver tolerance (early termination)"},
    {"name": "contact_mass", "type": "number", "default": 5.0, "min": 1e-6, "max": 1e6, "max_open": True,
     "doc": "kg: turns ODE's mass-independent contact spring into MuJoCo's reference per unit effective mass"},
]

# fixed at the C++ adapter's defaults (not options here)
_LS_ITERATIONS = 50
_CONTACT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)  # dmin, dmax, width, midpoint, power
_LIMIT_SOLREF = (0.001, 1.0)                     # hinge and universal stops: hard in ODE (ERP 0.2, CFM 1e-10)
_LIMIT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
_MAX_STOP_GAIN = 3.0                             # cap on the soft stops' Cardan gradients (as the C++ adapter)

_INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST, "rk4": mujoco.mjtIntegrator.mjINT_RK4}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
            "pgs": mujoco.mjtSolver.mjSOL_PGS}
_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_BAD = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                         mujoco.mjtWarning.mjWARN_BADQPOS)]
_FULL = [int(w) for w in (mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL)]
_WATCHED = np.array(_BAD + _FULL)


def _diverged(msg: str) -> Exception:
    from locotest import SimulationDivergedError  # imported late: locotest need not be loaded to read this file
    return SimulationDivergedError(msg)


# ---- small quaternion and rotation helpers (w, x, y, z; body to world) ----------------------------------

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qnormalize(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _qmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (..., 4) -> (..., 3, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=-2)


def _axis_angle(angle: float, axis: np.ndarray) -> np.ndarray:
    h = 0.5 * angle
    return np.concatenate([[math.cos(h)], math.sin(h) * np.asarray(axis, float)])


def _cardan_basis(e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """The orthonormal right-handed basis (e1, e2, e1 x e2) as the columns of a matrix."""
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


def _quat_from_z(n: np.ndarray) -> np.ndarray:
    """The shortest rotation (w, x, y, z) taking +z onto the unit vector n."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.concatenate([[1.0 + c], np.cross(z, n)])
    return q / np.linalg.norm(q)


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.where(a > math.pi, a - 2 * math.pi, np.where(a <= -math.pi, a + 2 * math.pi, a))


def _vec(v) -> np.ndarray:
    return np.asarray(v, dtype=float)


# ---- the character's joints in MuJoCo's terms -------------------------------------------------------------

def _chain_layout(joint: dict, quirks: dict) -> tuple[list[np.ndarray], list[int]]:
    """The hinge axes of a hinge or universal joint in chain order and which joint coordinate each takes."""
    if joint["type"] == "hinge":
        return [_vec(joint["axis"])], [0]
    if joint["type"] == "universal":
        if quirks["universal_axes_reversed"]:
            # the original's quirk: q_rel = Q(beta, b) Q(alpha, a), first about the child's axis b
            return [_vec(joint["axis_b"]), _vec(joint["axis_a"])], [1, 0]
        return [_vec(joint["axis_a"]), _vec(joint["axis_b"])], [0, 1]
    raise ValueError(f"no hinge chain for a {joint['type']} joint")


def _joint_coordinates(joint: dict, quirks: dict, q_parent: np.ndarray, q_child: np.ndarray) -> np.ndarray:
    """Coordinates of one joint from the two bodies' orientations (the same definition as the C++ core)."""
    q = _qmul(_qconj(q_parent), q_child)
    if joint["type"] == "hinge":
        return np.array([2.0 * math.atan2(float(q[1:] @ _vec(joint["axis"])), q[0]), 0.0, 0.0])
    R = _qmat(q)
    if joint["type"] == "universal":
        a, b = _vec(joint["axis_a"]), _vec(joint["axis_b"])
        if quirks["universal_axes_reversed"]:
            B = _cardan_basis(b, a)
            e = _xyz_angles(B.T @ R @ B)
            return np.array([e[1], e[0], 0.0])
        B = _cardan_basis(a, b)
        e = _xyz_angles(B.T @ R @ B)
        return np.array([e[0], e[1], 0.0])
    # ball: q_rel = Q(phi0, swing1) Q(phi1, swing2) Q(phi2, twist); swing1 x swing2 = -twist
    B = _cardan_basis(_vec(joint["swing1"]), _vec(joint["swing2"]))
    e = _xyz_angles(B.T @ R @ B)
    return np.array([e[0], e[1], -e[2]])


class _Character:
    """One character's model dict and its compiled ids."""

    def __init__(self, model: dict):
        self.model = model
        self.fixed = False
        self.n = len(model["bodies"])
        self.root = int(model["root"])
        self.body = np.zeros(self.n, dtype=np.intp)       # MuJoCo body id per character body
        self.root_body = -1
        self.root_qpos = self.root_dof = -1
        self.joints: list[dict] = []                       # per joint: qpos/dof addresses
        self.parent = np.array([j["parent"] for j in model["joints"]], dtype=np.intp)
        self.child = np.array([j["child"] for j in model["joints"]], dtype=np.intp)
        self.incidence = np.zeros((0, len(model["joints"])))  # (nbody, n_joints), set by the rebuild
        self.contacts = np.zeros((0, 7))

    def breadth_first_joints(self) -> list[int]:
        joints, order, frontier = self.model["joints"], [], [self.root]
        while frontier:
            nxt = []
            for b in frontier:
                for j, jt in enumerate(joints):
                    if jt["parent"] == b:
                        order.append(j)
                        nxt.append(jt["child"])
            frontier = nxt
        return order


class MujocoPythonEngine:
    """MuJoCo over its Python package behind locotest's engine interface (see :class:`locotest.PythonEngine`).

    Every character lives in one mjModel, rebuilt when a character is added or its root fixed (the states
    of the others are kept).
    """

    def __init__(self, options: dict | None = None):
        o = {d["name"]: d["default"] for d in OPTIONS}
        o.update(options or {})
        self._o = o
        self._dt = 0.0005  # the step the model is compiled for until step() says otherwise
        self._chars: list[_Character] = []
        self.m: mujoco.MjModel | None = None
        self.d: mujoco.MjData | None = None
        self._unusable = ""
        self._forces = np.zeros((64, 6))  # scratch: contact-frame forces of one step
        self._terrain: dict = {"ground_height": 0.0, "boxes": [], "planes": []}
        self._record: list | None = None  # each step's applied forces, while recording (locotest bench)
        self._record_start = None

    # ---- the interface ------------------------------------------------------------------------------

    def options(self) -> dict:
        return dict(self._o)

    def add_character(self, model: dict, pose: np.ndarray) -> int:
        self._check_usable()
        pose = np.array(pose, dtype=float)
        if pose.shape != (len(model["bodies"]), 13):
            raise ValueError(f"add_character: pose must be (n_bodies, 13) = ({len(model['bodies'])}, 13), "
                             f"got {pose.shape}")
        states = self._all_states()
        self._chars.append(_Character(model))
        states.append(pose)
        try:
            self._rebuild(states)
        except Exception:
            self._chars.pop()
            raise
        return len(self._chars) - 1

    def set_terrain(self, terrain: dict) -> None:
        if self._chars:
            raise RuntimeError("mujoco-python: set_terrain after the first character")
        self._terrain = {"ground_height": float(terrain["ground_height"]), "boxes": list(terrain["boxes"]),
                         "planes": list(terrain["planes"])}

    def fix_root(self, character: int, fixed: bool) -> None:
        self._check_usable()
        ch = self._at(character)
        if ch.fixed == bool(fixed):
            return
        states = self._all_states()
        ch.fixed = bool(fixed)
        # a held root stands still, like ODE's fixed joint after its first step
        states[character][ch.root, 7:13] = 0.0
        self._rebuild(states)

    def set_bodies(self, character: int, states: np.ndarray) -> None:
        self._check_usable()
        self._write_state(self._at(character), np.asarray(states, dtype=float))
        mujoco.mj_forward(self.m, self.d)
        self._check_state()

    def read_bodies(self, character: int, out: np.ndarray) -> None:
        ch = self._at(character)
        self._read_state(ch, out)

    def add_joint_torques(self, character: int, torques: np.ndarray) -> None:
        # xfrc_applied's torque part, world frame: +tau on each joint's parent, -tau on its child
        self.d.xfrc_applied[:, 3:] += self._at(character).incidence @ torques

    def add_body_wrench(self, character: int, body: int, force: Sequence[float], torque: Sequence[float]) -> None:
        ch = self._at(character)
        if not 0 <= body < ch.n:
            raise IndexError(f"body index {body} out of range: the character has {ch.n} bodies")
        # xfrc_applied acts at the body's CM (xipos), which is the body frame's origin here
        w = self.d.xfrc_applied[ch.body[body]]
        w[:3] += force
        w[3:] += torque

    def step(self, dt: float) -> None:
        if self._unusable:
            self._check_usable()
        m, d = self.m, self.d
        if dt != self._dt:  # the model's timestep is only ever set here and at the rebuild (to self._dt)
            if not (dt > 0 and math.isfinite(dt)):
                raise ValueError(f"step: dt must be > 0 and finite, got {dt}")
            m.opt.timestep = dt
            self._dt = dt
            self._apply_softness()
        self._apply_soft_stops(dt)
        if self._record is not None:
            if self._record_start is None:
                self._record_start = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time)
            self._record.append(d.xfrc_applied.copy())
        watched = d.warning.number[_WATCHED].sum()
        mujoco.mj_step(m, d)
        self._read_contacts()
        d.xfrc_applied[:] = 0.0
        # positions and velocities of every body for the new qpos/qvel, without collision or constraints
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        counts = d.warning.number
        if counts[_WATCHED].sum() > watched:
            if counts[_FULL].sum():
                self._unusable = "MuJoCo ran out of contact/constraint memory"
                raise RuntimeError(self._unusable)
            self._unusable = "MuJoCo reports a numerical blow-up"
            raise _diverged(self._unusable)
        self._check_state()

    def contacts(self, character: int) -> np.ndarray:
        return self._at(character).contacts

    def mass_properties(self, character: int):
        ch = self._at(character)
        return self.m.body_mass[ch.body].copy(), self.m.body_inertia[ch.body].copy()

    def degrees_of_freedom(self, character: int) -> int:
        ch = self._at(character)
        mine = np.isin(self.m.jnt_bodyid, ch.body)
        per_type = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3}
        return int(sum(per_type.get(int(t), 1) for t in self.m.jnt_type[mine]))

    # ---- the bare library loop (locotest bench) ----------------------------------------------------------

    def start_recording(self) -> None:
        """Records every step's applied forces from the next step on, for :meth:`bare_replay`."""
        self._record, self._record_start = [], None

    def bare_replay(self) -> tuple[float, bool]:
        """Steps again over the recorded steps with mj_step alone and the recorded forces, from the state the
        recording began in: MuJoCo's own loop, the floor of a step. Returns the seconds per step and whether it
        ends in the state the engine is in; the recording starts over from here."""
        import time
        if not self._record:
            raise RuntimeError("bare_replay: nothing recorded (start_recording, then step)")
        m, d = self.m, self.d
        end = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), d.time)
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = self._record_start
        forces = self._record
        t0 = time.perf_counter()
        for x in forces:
            d.xfrc_applied[:] = x
            mujoco.mj_step(m, d)
        t = (time.perf_counter() - t0) / len(forces)
        same = bool(np.array_equal(d.qpos, end[0]) and np.array_equal(d.qvel, end[1]))
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:], d.time = end
        d.xfrc_applied[:] = 0.0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        self.start_recording()
        return t, same

    # ---- model building ----------------------------------------------------------------------------

    def _all_states(self) -> list[np.ndarray]:
        out = []
        for ch in self._chars:
            s = np.zeros((ch.n, 13))
            self._read_state(ch, s)
            out.append(s)
        return out

    def _friction(self, body: dict, ground: dict) -> float:
        return min(body["friction"], ground["friction"])  # as the original: the smaller of the two

    def _rebuild(self, states: list[np.ndarray]) -> None:
        o = self._o
        spec = mujoco.MjSpec()
        c = spec.compiler
        c.degree = False  # radians
        c.autolimits = False
        c.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE  # inertia as the character gives it
        c.boundmass = 0.0
        c.boundinertia = 0.0
        # settotalmass (deprecated in MuJoCo 4) keeps its default, off, as in the C++ adapter
        c.balanceinertia = False
        c.fusestatic = False
        c.alignfree = False
        op = spec.option
        op.timestep = self._dt
        op.gravity = [0.0, float(o["gravity"]), 0.0]  # y is up
        op.integrator = _INTEGRATORS[o["integrator"]]
        op.solver = _SOLVERS[o["solver"]]
        op.cone = _CONES[o["cone"]]
        op.iterations = int(o["iterations"])
        op.ls_iterations = _LS_ITERATIONS
        op.tolerance = float(o["tolerance"])
        op.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)  # a blow-up must be seen, not reset
        spec.memory = (16 << 20) + len(self._chars) * (4 << 20)

        ground = self._chars[0].model["ground"]
        # MuJoCo planes face +z: turn +z onto +y. Ground: contype 2, affinity 1; character geoms: contype 1,
        # affinity 2 -> only character-ground pairs collide; with several characters (a shared world) their
        # geoms take affinity 3 too, and every pair of bodies of one character is excluded (no self-collision)
        crowd = len(self._chars) > 1
        spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                                quat=[math.sqrt(0.5), -math.sqrt(0.5), 0, 0], contype=2, conaffinity=1, condim=3,
                                priority=0, friction=[ground["friction"], 0.005, 0.0001],
                                pos=[0.0, self._terrain["ground_height"], 0.0])
        # terrain pieces: static geoms with the ground's collision classes and friction
        for b in self._terrain["boxes"]:
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(b["center"]), quat=list(b["orientation"]),
                                    size=[0.5 * float(v) for v in b["size"]], contype=2, conaffinity=1, condim=3,
                                    priority=0, friction=[ground["friction"], 0.005, 0.0001])
        for p in self._terrain["planes"]:
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, pos=list(p["point"]),
                                    quat=list(_quat_from_z(_vec(p["normal"]))), size=[0, 0, 1], contype=2,
                                    conaffinity=1, condim=3, priority=0, friction=[ground["friction"], 0.005, 0.0001])
        geoms: list[tuple[str, int, int]] = []  # geom name, character, body
        for ci, ch in enumerate(self._chars):
            cm = ch.model
            prefix = f"c{ci}/"
            bodies: dict[int, Any] = {}

            def make_body(parent, i):
                bd = cm["bodies"][i]
                # the body frame is the CM frame: inertial at the origin, principal axes = body axes
                mb = parent.add_body(name=prefix + bd["name"], mass=bd["mass"], ipos=[0, 0, 0],
                                     inertia=list(bd["inertia"]), iquat=[1, 0, 0, 0], explicitinertial=True)
                mu = self._friction(bd, cm["ground"])
                for k, sh in enumerate(bd["shapes"]):
                    name = f"{prefix}{bd['name']}/{k}"
                    # the character geom decides friction and softness of its ground contacts (priority 1)
                    common = dict(name=name, contype=1, conaffinity=3 if crowd else 2, condim=3, priority=1,
                                  friction=[mu, 0.005, 0.0001], mass=0.0, density=0.0)
                    if sh["type"] == "capsule":
                        mb.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=list(sh["p1"]) + list(sh["p2"]),
                                    size=[sh["radius"], 0, 0], **common)
                    elif sh["type"] == "box":
                        mb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(sh["center"]),
                                    size=[0.5 * s for s in sh["size"]], **common)
                    elif sh["type"] == "sphere":
                        mb.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(sh["center"]),
                                    size=[sh["radius"], 0, 0], **common)
                    else:
                        raise ValueError(f"body '{bd['name']}': shape type {sh['type']!r} is not capsule, box or sphere")
                    geoms.append((name, ci, i))
                bodies[i] = mb
                return mb

            rb = make_body(spec.worldbody, ch.root)
            if ch.fixed:
                # no joint: the root is welded to the world where it stands (moved by writing body_pos)
                rs = states[ci][ch.root]
                rb.pos = rs[0:3]
                rb.quat = rs[3:7] / np.linalg.norm(rs[3:7])
            else:
                rb.pos = list(cm["bodies"][ch.root]["position"])
                fj = rb.add_freejoint(name=prefix + "root")
                fj.align = mujoco.mjtAlignFree.mjALIGNFREE_FALSE
            for j in ch.breadth_first_joints():
                jt = cm["joints"][j]
                mb = make_body(bodies[jt["parent"]], jt["child"])
                # identity pose: every frame is world-aligned, so offsets are plain differences
                mb.pos = _vec(cm["bodies"][jt["child"]]["position"]) - _vec(cm["bodies"][jt["parent"]]["position"])
                if jt["type"] == "ball":
                    # the stops act as ODE's Euler-motor stops do, as torques (_apply_soft_stops)
                    mb.add_joint(name=prefix + jt["name"], type=mujoco.mjtJoint.mjJNT_BALL, pos=list(jt["anchor_child"]),
                                 limited=mujoco.mjtLimited.mjLIMITED_FALSE)
                    continue
                axes, coord = _chain_layout(jt, cm["quirks"])
                lim = _coordinate_limits(jt)
                for k, (axis, ck) in enumerate(zip(axes, coord)):
                    lo, hi = lim[ck]
                    h = mb.add_joint(name=f"{prefix}{jt['name']}/{k}", type=mujoco.mjtJoint.mjJNT_HINGE,
                                     pos=list(jt["anchor_child"]), axis=list(axis))
                    # a stop beyond +-pi on both sides never binds in ODE's angles: no limit
                    if lo <= -math.pi and hi >= math.pi:
                        h.limited = mujoco.mjtLimited.mjLIMITED_FALSE
                    else:
                        h.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                        h.range = [lo, hi]
                        h.solref_limit = list(_LIMIT_SOLREF)
                        h.solimp_limit = list(_LIMIT_SOLIMP)

            if crowd:
                names = [prefix + b["name"] for b in cm["bodies"]]
                for i in range(len(names)):
                    for k in range(i + 1, len(names)):
                        spec.add_exclude(bodyname1=names[i], bodyname2=names[k])

        m = spec.compile()  # raises ValueError on a model MuJoCo refuses; the old model stays in place
        d = mujoco.MjData(m)
        self.m, self.d = m, d
        try:
            self._finish_rebuild(geoms, states)
        except Exception as e:
            # the old model is gone and the new one is not right: nothing is safe to step any more
            self._unusable = self._unusable or str(e)
            raise

    def _finish_rebuild(self, geoms: list[tuple[str, int, int]], states: list[np.ndarray]) -> None:
        m = self.m
        name2id = lambda kind, name: mujoco.mj_name2id(m, kind, name)  # noqa: E731
        OBJ_BODY, OBJ_JOINT, OBJ_GEOM = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM
        self._geom_char = np.full(m.ngeom, -1, dtype=np.intp)
        self._geom_body = np.full(m.ngeom, -1, dtype=np.intp)
        for name, ci, i in geoms:
            g = name2id(OBJ_GEOM, name)
            self._geom_char[g], self._geom_body[g] = ci, i
        # the ball joints' soft stops of every character, batched
        stops = dict(parent=[], child=[], swing1=[], swing2=[], twist=[], lo=[], hi=[], active=[], erp=[], cfm=[])
        for ci, ch in enumerate(self._chars):
            cm, prefix = ch.model, f"c{ci}/"
            ch.body = np.array([name2id(OBJ_BODY, prefix + b["name"]) for b in cm["bodies"]], dtype=np.intp)
            # +tau on the parent, -tau on the child, as one (nbody, n_joints) matrix over MuJoCo's bodies
            ch.incidence = np.zeros((m.nbody, len(cm["joints"])))
            ch.incidence[ch.body[ch.parent], np.arange(len(ch.parent))] += 1.0
            ch.incidence[ch.body[ch.child], np.arange(len(ch.child))] -= 1.0
            ch.root_body = int(ch.body[ch.root])
            ch.root_qpos = ch.root_dof = -1
            if not ch.fixed:
                jid = name2id(OBJ_JOINT, prefix + "root")
                ch.root_qpos, ch.root_dof = int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])
            ch.joints = []
            for jt in cm["joints"]:
                info: dict[str, Any] = {}
                if jt["type"] == "ball":
                    jid = name2id(OBJ_JOINT, prefix + jt["name"])
                    info.update(ball_qpos=int(m.jnt_qposadr[jid]), ball_dof=int(m.jnt_dofadr[jid]))
                    lim = _coordinate_limits(jt)
                    stops["parent"].append(ch.body[jt["parent"]])
                    stops["child"].append(ch.body[jt["child"]])
                    for k in ("swing1", "swing2", "twist"):
                        stops[k].append(_vec(jt[k]))
                    stops["lo"].append(lim[:, 0])
                    stops["hi"].append(lim[:, 1])
                    stops["active"].append(~((lim[:, 0] <= -math.pi) & (lim[:, 1] >= math.pi)))
                    stops["erp"].append(jt["limit_erp"])
                    stops["cfm"].append(jt["limit_cfm"])
                else:
                    axes, coord = _chain_layout(jt, cm["quirks"])
                    ids = [name2id(OBJ_JOINT, f"{prefix}{jt['name']}/{k}") for k in range(len(axes))]
                    info.update(qpos=[int(m.jnt_qposadr[i]) for i in ids], dof=[int(m.jnt_dofadr[i]) for i in ids],
                                axes=axes, coord=coord)
                ch.joints.append(info)
        self._stops = None
        if stops["parent"]:
            s = {k: np.array(v) for k, v in stops.items()}
            n_stops = len(s["parent"])
            # + on the child, - on the parent, as one (nbody, n_stops) matrix
            s["incidence"] = np.zeros((m.nbody, n_stops))
            s["incidence"][s["child"], np.arange(n_stops)] += 1.0
            s["incidence"][s["parent"], np.arange(n_stops)] -= 1.0
            s["basis"] = _cardan_basis(s["swing1"], s["swing2"])  # (n_stops, 3, 3)
            s["parent_child"] = np.concatenate([s["parent"], s["child"]])
            s["lo_or_inf"] = np.where(s["active"], s["lo"], -np.inf)
            s["hi_or_inf"] = np.where(s["active"], s["hi"], np.inf)
            s["swing1xswing2"] = np.cross(s["swing1"], s["swing2"])
            self._stops = s
        self._verify_model()
        self._apply_softness()
        for ch, st in zip(self._chars, states):
            self._write_state(ch, st)
        mujoco.mj_forward(self.m, self.d)
        self._check_state()

    def _verify_model(self) -> None:
        """The compiled model must carry the character's figures: masses, inertias, CM frames."""
        m = self.m
        for ch in self._chars:
            mass = np.array([b["mass"] for b in ch.model["bodies"]])
            inertia = np.array([b["inertia"] for b in ch.model["bodies"]])
            if (np.abs(m.body_mass[ch.body] - mass).max() > 1e-9 or np.abs(m.body_inertia[ch.body] - inertia).max() > 1e-9
                    or np.any(m.body_ipos[ch.body] != 0) or np.any(m.body_iquat[ch.body, 0] != 1)):
                raise RuntimeError("mujoco-python: the compiled model differs from the character's mass properties")

    def _apply_softness(self) -> None:
        """ODE's contact softness of each body, turned into a MuJoCo reference at the current dt."""
        m, dt, cm_ = self.m, self.m.opt.timestep, float(self._o["contact_mass"])
        for g in np.flatnonzero(self._geom_char >= 0):
            bd = self._chars[self._geom_char[g]].model["bodies"][self._geom_body[g]]
            # ODE spring per contact: k = ERP/(dt CFM) N/m, c = (1 - ERP)/CFM N s/m; per unit effective mass k/m
            # and c/m; MuJoCo's (timeconst, dampratio) reference gives damping 2/timeconst, w = 1/(tc zeta)
            k = bd["soft_erp"] / (dt * bd["soft_cfm"]) / cm_
            b = (1 - bd["soft_erp"]) / bd["soft_cfm"] / cm_
            tc, zeta = 2.0 / b, b / (2.0 * math.sqrt(k))
            # MuJoCo's reference is unstable below two steps: stiffest stable, at most critically damped
            if tc < 2 * dt:
                tc, zeta = 2 * dt, min(zeta, 1.0)
            m.geom_solref[g] = (tc, zeta)
            m.geom_solimp[g] = _CONTACT_SOLIMP

    def _apply_soft_stops(self, dt: float) -> None:
        """ODE's soft Euler-motor stops of the ball joints, all at once: per Cardan coordinate phi_k about its
        world axis u_k (swing1 in the parent, swing2 after phi0, twist in the child), beyond a stop a torque
        k (stop - phi_k) - c rate_k with k = ERP/(dt CFM), c = (1 - ERP)/CFM that pushes back, never pulls;
        +tau on the child, -tau on the parent; along each angle's gradient (capped), like the C++ adapter's
        defaults (stop_axes 'gradient', cardan_branch 'nearest')."""
        s = self._stops
        if s is None:
            return
        d = self.d
        R = d.xmat[s["parent_child"]].reshape(2, -1, 3, 3)  # parents' and children's rotations
        Rp, Rc = R[0], R[1]
        # the relative rotation Rp^T Rc in each joint's Cardan basis B: (Rp B)^T (Rc B)
        PC = np.matmul(R, s["basis"])
        r = np.matmul(PC[0].transpose(0, 2, 1), PC[1])
        phi = _xyz_angles(r)
        phi[:, 2] *= -1.0  # swing1 x swing2 = -twist: the third angle is about -twist
        # an inactive stop's range is (-inf, inf): it never adds to the violation
        lo, hi, active = s["lo_or_inf"], s["hi_or_inf"], s["active"]

        def violation(p):
            return np.maximum(0.0, np.maximum(p - hi, lo - p)).sum(axis=1)

        over = violation(phi)
        if not over.max() > 0:
            return
        # the same rotation as (phi0 + pi, +-pi - phi1, phi2 + pi): past the Cardan singularity the principal
        # angles jump by pi, and a stop reading them would kick; take the branch nearer the stops
        alt = np.stack([_wrap(phi[:, 0] + math.pi), np.where(phi[:, 1] >= 0, math.pi, -math.pi) - phi[:, 1],
                        _wrap(phi[:, 2] + math.pi)], axis=1)
        over_alt = violation(alt)
        take = over_alt < over
        phi = np.where(take[:, None], alt, phi)
        over = np.where(take, over_alt, over)
        on = over > 0
        if not np.any(on):
            return
        cvel = d.cvel
        w_rel = cvel[s["child"], 0:3] - cvel[s["parent"], 0:3]  # cvel's rotational part: world angular velocity
        s1, s2, tw = s["swing1"], s["swing2"], s["twist"]
        u0 = np.einsum("nij,nj->ni", Rp, s1)
        # swing2 turned by phi0 about swing1 (Rodrigues), then into the world by the parent
        c0, s0 = np.cos(phi[:, 0])[:, None], np.sin(phi[:, 0])[:, None]
        v1 = c0 * s2 + s0 * s["swing1xswing2"] + (1 - c0) * s1 * np.sum(s1 * s2, axis=1, keepdims=True)
        u1 = np.einsum("nij,nj->ni", Rp, v1)
        u2 = np.einsum("nij,nj->ni", Rc, tw)
        U = np.stack([u0, u1, u2], axis=-1)  # columns u_k
        # w_rel = sum_k phi_k' u_k, so phi_k' = g_k . w_rel with g_k the rows of U^-1: a torque s_k g_k does
        # the work s_k phi_k', which keeps the stop springs conservative; near phi1 = +-pi/2 the gradients grow
        # like 1/cos(phi1): capped, so that the explicit spring stays stable
        g = U.transpose(0, 2, 1).copy()  # rows u_k where U is near singular
        ok = np.abs(np.linalg.det(U)) > 1e-9
        if np.any(ok):
            inv = np.linalg.inv(U[ok])
            norm = np.linalg.norm(inv, axis=2, keepdims=True)
            g[ok] = inv * np.minimum(1.0, _MAX_STOP_GAIN / np.maximum(norm, 1e-300))
        kp = (s["erp"] / (dt * s["cfm"]))[:, None]
        kd = ((1 - s["erp"]) / s["cfm"])[:, None]
        rate = np.einsum("nkj,nj->nk", g, w_rel)
        push_down = np.minimum(0.0, -kp * (phi - hi) - kd * rate)
        push_up = np.maximum(0.0, kp * (lo - phi) - kd * rate)
        mag = np.where(phi > hi, push_down, np.where(phi < lo, push_up, 0.0))
        mag = np.where(active & on[:, None], mag, 0.0)
        tau = np.einsum("nk,nkj->nj", mag, g)
        d.xfrc_applied[:, 3:] += s["incidence"] @ tau

    # ---- state ---------------------------------------------------------------------------------------

    def _read_state(self, ch: _Character, out: np.ndarray) -> None:
        d, b = self.d, ch.body
        p = d.xipos[b]
        out[:, 0:3] = p
        out[:, 3:7] = d.xquat[b]
        # cvel: (rotation, translation) at the subtree CM of the body's root body (for every body of a
        # character, the character's root: it hangs from the world), world frame; moved to each CM:
        # v(p) = v(c) + w x (p - c)
        v = d.cvel[b]
        w = v[:, 0:3]
        r = p - d.subtree_com[ch.root_body]
        out[:, 7] = v[:, 3] + (w[:, 1] * r[:, 2] - w[:, 2] * r[:, 1])
        out[:, 8] = v[:, 4] + (w[:, 2] * r[:, 0] - w[:, 0] * r[:, 2])
        out[:, 9] = v[:, 5] + (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0])
        out[:, 10:13] = w

    def _write_state(self, ch: _Character, states: np.ndarray) -> None:
        m, d, cm = self.m, self.d, ch.model
        if states.shape != (ch.n, 13):
            raise ValueError(f"set_bodies: states must be ({ch.n}, 13), got {states.shape}")
        quats = _qnormalize(states[:, 3:7])
        r = states[ch.root]
        qr = quats[ch.root]
        if ch.fixed:
            m.body_pos[ch.body[ch.root]] = r[0:3]
            m.body_quat[ch.body[ch.root]] = qr
        else:
            a, v = ch.root_qpos, ch.root_dof
            d.qpos[a:a + 3] = r[0:3]
            d.qpos[a + 3:a + 7] = qr
            # free joint: linear velocity of the body origin (= CM) in the world, angular velocity in the body
            d.qvel[v:v + 3] = r[7:10]
            d.qvel[v + 3:v + 6] = _qmat(qr).T @ r[10:13]
        for j, jt in enumerate(cm["joints"]):
            info = ch.joints[j]
            p, c = jt["parent"], jt["child"]
            qp, qc = quats[p], quats[c]
            w_diff = states[c, 10:13] - states[p, 10:13]
            if jt["type"] == "ball":
                # qpos: the child's rotation in the parent; qvel: its angular velocity in the child's frame
                d.qpos[info["ball_qpos"]:info["ball_qpos"] + 4] = _qnormalize(_qmul(_qconj(qp), qc))
                d.qvel[info["ball_dof"]:info["ball_dof"] + 3] = _qmat(qc).T @ w_diff
                continue
            coords = _joint_coordinates(jt, cm["quirks"], qp, qc)
            # relative angular velocity in the parent frame = sum of hinge rates times their current axes
            w_rel = _qmat(qp).T @ w_diff
            J = np.zeros((3, len(info["axes"])))
            acc = np.array([1.0, 0.0, 0.0, 0.0])
            for k, (axis, ck) in enumerate(zip(info["axes"], info["coord"])):
                d.qpos[info["qpos"][k]] = coords[ck]
                J[:, k] = _qmat(acc) @ axis
                acc = _qmul(acc, _axis_angle(coords[ck], axis))
            # least squares: a state off the joint's reachable velocities keeps its nearest part
            rates = np.linalg.lstsq(J, w_rel, rcond=None)[0]
            for k, dof in enumerate(info["dof"]):
                d.qvel[dof] = rates[k]

    def _read_contacts(self) -> None:
        m, d = self.m, self.d
        for ch in self._chars:
            ch.contacts = _EMPTY
        n = d.ncon
        if n == 0:
            return
        con = d.contact
        geom = con.geom
        c0, c1 = self._geom_char[geom[:, 0]], self._geom_char[geom[:, 1]]
        # efc_address is -1 for a contact MuJoCo leaves out (exclude != 0: e.g. a held root on the ground)
        keep = ((c0 >= 0) != (c1 >= 0)) & (con.efc_address >= 0)
        if keep.all():
            keep, frame, pos = range(n), con.frame, con.pos  # the common case: every contact counts
        else:
            keep = np.flatnonzero(keep)
            if keep.size == 0:
                return
            geom, c0, c1, frame, pos = geom[keep], c0[keep], c1[keep], con.frame[keep], con.pos[keep]
        k = len(geom)
        f = self._forces[:k] if k <= len(self._forces) else np.zeros((k, 6))
        for r, i in enumerate(keep):
            mujoco.mj_contactForce(m, d, i, f[r])
        # the contact-frame force (rows of `frame`: the normal, two tangents) acts on geom[1]: the ground's
        # force on the character's geom, turned into the world; negated where the character's geom is geom[0]
        out = np.empty((k, 7))
        out[:, 4:7] = f[:, 0:1] * frame[:, 0:3] + f[:, 1:2] * frame[:, 3:6] + f[:, 2:3] * frame[:, 6:9]
        out[:, 1:4] = pos
        first = c0 >= 0
        if first.any():
            out[first, 4:7] *= -1.0
            out[:, 0] = np.where(first, self._geom_body[geom[:, 0]], self._geom_body[geom[:, 1]])
        else:
            out[:, 0] = self._geom_body[geom[:, 1]]
        if len(self._chars) == 1:
            self._chars[0].contacts = out
        else:
            chars = np.where(first, c0, c1)
            for ci in np.unique(chars):
                self._chars[ci].contacts = out[chars == ci]

    # ---- checks ----------------------------------------------------------------------------------------

    def _check_state(self) -> None:
        # a sum is finite only if every term is (a finite overflow to inf is a blow-up too)
        if not math.isfinite(self.d.qpos.sum() + self.d.qvel.sum()):
            self._unusable = "MuJoCo state is not finite"
            raise _diverged(self._unusable)

    def _check_usable(self) -> None:
        if self._unusable:
            raise RuntimeError(f"the mujoco-python engine is unusable after an earlier failure: {self._unusable}")

    def _at(self, character: int) -> _Character:
        if not 0 <= character < len(self._chars):
            raise IndexError(f"character id {character} out of range: {len(self._chars)} characters")
        return self._chars[character]


_EMPTY = np.zeros((0, 7))


def register_mujoco_python(name: str = "mujoco-python", replace: bool = False, engine_class=MujocoPythonEngine) -> str:
    """Registers the engine under ``name`` (``World(name, iterations=..., ...)`` from then on); returns the name.

    ``engine_class`` lets a test register a variant (a subclass) under another name.
    """
    from locotest import register_engine
    register_engine(name, engine_class, options=OPTIONS, library=f"MuJoCo {mujoco.__version__} (Python)",
                    solver="Newton, pyramidal cone, Euler (by default), over the mujoco Python package",
                    replace=replace)
    return name
