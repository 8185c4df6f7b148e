"""The character and its motion in formats other tools read: MJCF (MuJoCo), URDF (robotics tools) and BVH
(Blender and other animation tools). See docs/visualisation.md#formats."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from . import world as _world

# rotation taking locotest's y-up frame to a z-up one (x forward -> ... as scene.Y_UP_TO_Z_UP): 120 deg about (1,1,1)
Z_UP_QUAT = (0.5, 0.5, 0.5, 0.5)
UPS = ("z", "y")


def _f(v) -> str:
    # the shortest text that reads back as the same double
    return " ".join(repr(float(x)) for x in np.ravel(v))


def hinge_chain(model: dict, joint: dict) -> list[tuple[np.ndarray, int]]:
    """A joint as hinges applied one after the other (each in the frame the previous ones turned), with the
    joint coordinate (docs/character_format.md) each one carries: hinge [axis]; universal [b, a] (or [a, b]
    without the ``universal_axes_reversed`` quirk); ball [swing1, swing2, twist]."""
    t = joint["type"]
    if t == "hinge":
        return [(np.asarray(joint["axis"], float), 0)]
    if t == "universal":
        a, b = np.asarray(joint["axis_a"], float), np.asarray(joint["axis_b"], float)
        return [(b, 1), (a, 0)] if model["quirks"].get("universal_axes_reversed") else [(a, 0), (b, 1)]
    if t == "ball":
        return [(np.asarray(joint["swing1"], float), 0), (np.asarray(joint["swing2"], float), 1),
                (np.asarray(joint["twist"], float), 2)]
    raise ValueError(f"joint {joint['name']}: unknown type {t!r}")


def mujoco_settings(options: dict | None = None) -> dict:
    """The settings of the ``mujoco`` engine (``locotest.engine_options("mujoco")``), defaults filled in, the
    given ones checked against the engine's own table.

    Raises:
        ValueError: an unknown name, or a value of the wrong kind or out of its range.
    """
    table = {o["name"]: o for o in _world._core.engine_options("mujoco")}
    out = {name: o["default"] for name, o in table.items()}
    for name, value in (options or {}).items():
        o = table.get(name)
        if o is None:
            raise ValueError(f"mujoco option {name!r} is unknown; known: {', '.join(table)}")
        if o["type"] == "word":
            if value not in o["choices"]:
                raise ValueError(f"mujoco option {name}: expected {o['accepts']}, got {value!r}")
        else:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            if ok and o["type"] == "integer":
                ok = float(value) == int(value)
            if ok and o["min"] is not None:
                ok = value > o["min"] if o["min_open"] else value >= o["min"]
            if ok and o["max"] is not None:
                ok = value < o["max"] if o["max_open"] else value <= o["max"]
            if not ok:
                raise ValueError(f"mujoco option {name}: expected {o['accepts']}, got {value!r}")
        out[name] = value
    return out


def contact_reference(erp: float, cfm: float, dt: float, contact_mass: float) -> tuple[float, float]:
    """MuJoCo's (timeconst, dampratio) for ODE's contact spring of softness (erp, cfm) at dt, per unit of the
    effective mass ``contact_mass``, as the ``mujoco`` engine sets it (docs/engines.md, "Contact softness")."""
    k = erp / (dt * cfm) / contact_mass
    b = (1 - erp) / cfm / contact_mass
    tc, zeta = 2.0 / b, b / (2.0 * math.sqrt(k))
    # below two steps MuJoCo's reference is unstable: the stiffest stable one, at most critically damped
    if tc < 2 * dt:
        tc, zeta = 2 * dt, min(zeta, 1.0)
    return tc, zeta


_INTEGRATORS = {"euler": "Euler", "implicit": "implicit", "implicitfast": "implicitfast", "rk4": "RK4"}
_SOLVERS = {"newton": "Newton", "cg": "CG", "pgs": "PGS"}


def model_to_mjcf(model: dict, path=None, up: str = "z", limits: np.ndarray | None = None, dt: float = 0.0005,
                  options: dict | None = None) -> str:
    """MJCF of a character model (``locotest._core.character_model``) in the world the ``mujoco`` engine
    builds for it: nested bodies at their CM frames with their masses and principal inertias exactly, the
    collision shapes, each joint as its chain of hinges with the stops as ranges, a free root, the ground
    plane, and the engine's time step, gravity, integrator, solver and contact rules (each character geom
    outranks the ground, so its friction, min(body, ground), and its softness decide every contact).

    Args:
        model: the character model dict.
        path: also write the XML there.
        up: ``"z"`` (the character turned to MuJoCo's z-up convention) or ``"y"`` (locotest's frame,
            gravity along -y).
        limits: (joints, 3, 2) stops in joint coordinates (``World.joint_limits``); default: the model's own.
        dt: the time step, s.
        options: ``mujoco`` engine settings (``locotest.engine_options("mujoco")``: gravity, integrator,
            solver, friction, contact_mass, ...); the ones not given take the engine's defaults.

    Returns:
        The XML text.

    Raises:
        ValueError: an unknown ``up``, a dt that is not positive, an unknown option or one out of its range.
    """
    if up not in UPS:
        raise ValueError(f"up must be one of {', '.join(UPS)}, got {up!r}")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (0 < dt < math.inf):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    s = mujoco_settings(options)
    bodies, joints = model["bodies"], model["joints"]
    if limits is None:
        limits = _model_limits(model)
    root = ET.Element("mujoco", model=str(model["name"]))
    ET.SubElement(root, "compiler", angle="radian", autolimits="false", inertiafromgeom="false",
                  boundmass="0", boundinertia="0", balanceinertia="false", fusestatic="false", alignfree="false")
    g = float(s["gravity"])
    opt = ET.SubElement(root, "option", timestep=_f(dt), gravity=_f((0, 0, g) if up == "z" else (0, g, 0)),
                        integrator=_INTEGRATORS[s["integrator"]], solver=_SOLVERS[s["solver"]], cone=s["cone"],
                        iterations=str(int(s["iterations"])), ls_iterations=str(int(s["ls_iterations"])),
                        tolerance=_f(s["tolerance"]))
    # a blow-up shows as one, as in the engine, instead of a silent reset to the first state
    ET.SubElement(opt, "flag", autoreset="disable")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", rgb1="0.85 0.86 0.88",
                  rgb2="0.75 0.76 0.78", width="200", height="200", mark="edge", markrgb="0.5 0.5 0.5")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="1 1", texuniform="true")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", directional="true", pos="0 0 5" if up == "z" else "0 5 0",
                  dir="0 0 -1" if up == "z" else "0 -1 0")
    # character geoms collide with the ground only (contype 1 / conaffinity 2 against 2 / 1), and at the
    # higher priority their friction and softness are the contact's (MuJoCo would take the larger friction)
    ground = dict(name="ground", type="plane", size="0 0 1", material="grid", contype="2", conaffinity="1",
                  condim="3", priority="0", friction=_f((model["ground"]["friction"], 0.005, 0.0001)))
    if up == "y":
        ground["quat"] = _f((math.sqrt(0.5), -math.sqrt(0.5), 0, 0))
    ET.SubElement(world, "geom", **ground)
    solimp = _f([s[k] for k in ("contact_dmin", "contact_dmax", "contact_width", "contact_midpoint", "contact_power")])
    solimplimit = _f([s[k] for k in ("limit_dmin", "limit_dmax", "limit_width")])
    solreflimit = _f((s["limit_timeconst"], s["limit_dampratio"]))
    children: dict[int, list[int]] = {}
    for j, jt in enumerate(joints):
        children.setdefault(jt["parent"], []).append(j)

    def add_body(parent_el, i: int, pos, quat=None, joint: int | None = None):
        b = bodies[i]
        attrs = dict(name=b["name"], pos=_f(pos))
        if quat is not None:
            attrs["quat"] = _f(quat)
        el = ET.SubElement(parent_el, "body", **attrs)
        ET.SubElement(el, "inertial", pos="0 0 0", mass=_f(b["mass"]), diaginertia=_f(b["inertia"]))
        if joint is None:
            ET.SubElement(el, "freejoint", name="root", align="false")
        else:
            jt = joints[joint]
            for k, (axis, coord) in enumerate(hinge_chain(model, jt)):
                lo, hi = limits[joint][coord]
                ja = dict(name=f"{jt['name']}/{k}" if jt["type"] != "hinge" else jt["name"], type="hinge",
                          pos=_f(jt["anchor_child"]), axis=_f(axis))
                if not (lo <= -math.pi and hi >= math.pi):
                    ja.update(limited="true", range=_f((lo, hi)), solreflimit=solreflimit, solimplimit=solimplimit)
                else:
                    ja["limited"] = "false"
                if s["armature"] > 0:
                    ja["armature"] = _f(s["armature"])
                ET.SubElement(el, "joint", **ja)
        mu = s["friction"] if s["friction"] >= 0 else min(b["friction"], model["ground"]["friction"])
        if s["contact_timeconst"] > 0:
            solref = (s["contact_timeconst"], s["contact_dampratio"])
        else:
            solref = contact_reference(b["soft_erp"], b["soft_cfm"], dt, s["contact_mass"])
        for n, sh in enumerate(b["shapes"]):
            ga = dict(name=f"{b['name']}/{n}", contype="1", conaffinity="2", condim="3", priority="1",
                      friction=_f((mu, 0.005, 0.0001)), solref=_f(solref), solimp=solimp, mass="0")
            if sh["type"] == "capsule":
                ga.update(type="capsule", fromto=_f(np.r_[sh["p1"], sh["p2"]]), size=_f(sh["radius"]))
            elif sh["type"] == "box":
                ga.update(type="box", pos=_f(sh["center"]), size=_f(np.asarray(sh["size"]) * 0.5))
            elif sh["type"] == "sphere":
                ga.update(type="sphere", pos=_f(sh["center"]), size=_f(sh["radius"]))
            else:
                raise ValueError(f"body {b['name']}: unknown shape type {sh['type']!r}")
            ET.SubElement(el, "geom", **ga)
        for j in children.get(i, []):
            c = joints[j]["child"]
            add_body(el, c, np.asarray(bodies[c]["position"]) - np.asarray(b["position"]), joint=j)

    r = model["root"]
    rpos = np.asarray(bodies[r]["position"], float)
    if up == "z":
        from .scene import to_z_up
        add_body(world, r, to_z_up(rpos), quat=Z_UP_QUAT)
    else:
        add_body(world, r, rpos)
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        Path(path).write_text(text)
    return text


def _model_limits(model: dict) -> np.ndarray:
    # the stops in joint coordinates; the original's Euler motor reads (-phi0, phi1, -phi2) on ball joints
    out = np.zeros((len(model["joints"]), 3, 2))
    for j, jt in enumerate(model["joints"]):
        if jt["type"] == "hinge":
            out[j, 0] = jt["limit"]
        elif jt["type"] == "universal":
            out[j, 0], out[j, 1] = jt["limit_a"], jt["limit_b"]
        else:
            s1, s2, tw = (np.asarray(jt[k], float) for k in ("limit_swing1", "limit_swing2", "limit_twist"))
            if model["quirks"].get("ball_swing2_high_from_swing1"):
                # the original's middle stop takes swing1's high end (docs/controller.md, Q2)
                s2 = np.array([s2[0], s1[1]])
            out[j, 0], out[j, 1], out[j, 2] = -s1[::-1], s2, -tw[::-1]
    return out


# URDF readers refuse a moving link without mass (MuJoCo: "mass and inertia of moving bodies must be larger than
# mjMINVAL"): the links between the hinges of one joint carry this little (the lightest built-in body is 0.16 kg)
CHAIN_LINK_MASS = 1e-6
CHAIN_LINK_INERTIA = 1e-9


def model_to_urdf(model: dict, path=None, limits: np.ndarray | None = None) -> str:
    """URDF of a character model: a link per body with its mass and principal inertias, collision and
    visual shapes; each joint as revolute joints through links between the hinges (URDF has no ball joint)
    of ``CHAIN_LINK_MASS`` kg and ``CHAIN_LINK_INERTIA`` kg m^2 each, the stops as limits. Link frames sit at
    the joint centres (the root's at its CM) and are parallel to the body frames; locotest's axes, y up.

    Returns:
        The XML text.
    """
    bodies, joints = model["bodies"], model["joints"]
    if limits is None:
        limits = _model_limits(model)
    parent_joint = {jt["child"]: j for j, jt in enumerate(joints)}
    root = ET.Element("robot", name=str(model["name"]))

    def at(i: int) -> np.ndarray:
        # the link frame's origin in body i's CM frame
        return np.zeros(3) if i == model["root"] else np.asarray(joints[parent_joint[i]]["anchor_child"], float)

    def geometry(parent, s, shift):
        if s["type"] in ("box", "sphere"):
            ET.SubElement(parent, "origin", xyz=_f(np.asarray(s["center"]) + shift), rpy="0 0 0")
            g = ET.SubElement(parent, "geometry")
            if s["type"] == "box":
                ET.SubElement(g, "box", size=_f(s["size"]))
            else:
                ET.SubElement(g, "sphere", radius=f"{s['radius']:.12g}")
            return
        # a capsule as a cylinder along its segment (URDF has no capsule)
        p1, p2 = np.asarray(s["p1"], float), np.asarray(s["p2"], float)
        d = p2 - p1
        length = float(np.linalg.norm(d))
        g = ET.SubElement(parent, "geometry")
        if length < 1e-9:
            parent.insert(0, ET.Element("origin", xyz=_f(p1 + shift), rpy="0 0 0"))
            ET.SubElement(g, "sphere", radius=f"{s['radius']:.12g}")
            return
        z = d / length
        # rpy turning +z onto the segment: roll about x, then pitch about y
        roll, pitch = math.atan2(-z[1], z[2]), math.asin(max(-1.0, min(1.0, z[0])))
        parent.insert(0, ET.Element("origin", xyz=_f((p1 + p2) / 2 + shift), rpy=_f((roll, pitch, 0))))
        ET.SubElement(g, "cylinder", radius=f"{s['radius']:.12g}", length=f"{length:.12g}")

    def link(name, i=None):
        el = ET.SubElement(root, "link", name=name)
        inertial = ET.SubElement(el, "inertial")
        if i is None:
            ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=repr(CHAIN_LINK_MASS))
            k = repr(CHAIN_LINK_INERTIA)
            ET.SubElement(inertial, "inertia", ixx=k, iyy=k, izz=k, ixy="0", ixz="0", iyz="0")
            return
        b = bodies[i]
        shift = -at(i)
        ET.SubElement(inertial, "origin", xyz=_f(shift), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{b['mass']:.12g}")
        ix, iy, iz = b["inertia"]
        ET.SubElement(inertial, "inertia", ixx=f"{ix:.12g}", iyy=f"{iy:.12g}", izz=f"{iz:.12g}", ixy="0", ixz="0",
                      iyz="0")
        for s in b["shapes"]:
            for tag in ("visual", "collision"):
                geometry(ET.SubElement(el, tag), s, shift)

    for i, b in enumerate(bodies):
        link(b["name"], i)
    for j, jt in enumerate(joints):
        chain = hinge_chain(model, jt)
        parent = bodies[jt["parent"]]["name"]
        child = bodies[jt["child"]]["name"]
        for k, (axis, coord) in enumerate(chain):
            last = k == len(chain) - 1
            target = child if last else f"{jt['name']}_link{k}"
            if not last:
                link(target)
            el = ET.SubElement(root, "joint", name=jt["name"] if len(chain) == 1 else f"{jt['name']}_{k}",
                               type="revolute")
            ET.SubElement(el, "parent", link=parent)
            ET.SubElement(el, "child", link=target)
            xyz = np.asarray(jt["anchor_parent"], float) - at(jt["parent"]) if k == 0 else np.zeros(3)
            ET.SubElement(el, "origin", xyz=_f(xyz), rpy="0 0 0")
            ET.SubElement(el, "axis", xyz=_f(axis))
            lo, hi = limits[j][coord]
            lo, hi = max(lo, -math.pi), min(hi, math.pi)
            ET.SubElement(el, "limit", lower=f"{lo:.12g}", upper=f"{hi:.12g}", effort="1000", velocity="100")
            parent = target
    ET.indent(root)
    text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        Path(path).write_text(text)
    return text


# -- BVH ---------------------------------------------------------------------------------------------------

def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3, 3)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def _zxy_euler(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices as (z, x, y) angles in degrees with R = Rz(z) Rx(x) Ry(y)."""
    x = np.arcsin(np.clip(m[..., 2, 1], -1.0, 1.0))
    z = np.arctan2(-m[..., 0, 1], m[..., 1, 1])
    y = np.arctan2(-m[..., 2, 0], m[..., 2, 2])
    return np.degrees(np.stack([z, x, y], -1))


def recording_to_bvh(rec, path=None, scale: float = 1.0) -> str:
    """A recording as BVH: the skeleton is the character's joint tree (a node per body, at the joint that
    carries it, the root at the pelvis CM), one frame per sample, rotations as Z X Y Euler channels in
    degrees, positions in metres times ``scale`` (100 for centimetres); y up, as locotest's world.

    Returns:
        The BVH text.
    """
    from .scene import check_recordings
    (rec,) = check_recordings(rec)
    model = rec.model
    bodies, joints = model["bodies"], model["joints"]
    parent_joint = {jt["child"]: j for j, jt in enumerate(joints)}
    children: dict[int, list[int]] = {}
    for j, jt in enumerate(joints):
        children.setdefault(jt["parent"], []).append(jt["child"])
    r = model["root"]

    def origin_in_body(i: int) -> np.ndarray:
        # where node i sits in body i's CM frame: its joint centre, the CM for the root
        return np.zeros(3) if i == r else np.asarray(joints[parent_joint[i]]["anchor_child"], float)

    order: list[int] = []
    lines = ["HIERARCHY"]

    def write(i: int, depth: int):
        pad = "  " * depth
        name = bodies[i]["name"]
        if i == r:
            lines.append(f"ROOT {name}")
            off = np.zeros(3)
        else:
            p = joints[parent_joint[i]]["parent"]
            lines.append(f"{pad}JOINT {name}")
            off = np.asarray(joints[parent_joint[i]]["anchor_parent"], float) - origin_in_body(p)
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {_bvh_num(off * scale)}")
        if i == r:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        order.append(i)
        kids = children.get(i, [])
        for c in kids:
            write(c, depth + 1)
        if not kids:
            # the bone ends beyond the CM, as far again as the joint is before it
            end = -2.0 * origin_in_body(i)
            lines.append(f"{pad}  End Site")
            lines.append(f"{pad}  {{")
            lines.append(f"{pad}    OFFSET {_bvh_num(end * scale)}")
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    write(r, 0)
    q = np.asarray(rec.orientations, float)
    com = np.asarray(rec.com_world, float)
    R = _quat_to_matrix(q)
    frames = len(rec.time)
    cols = []
    root_pos = com[:, r] + np.einsum("fij,j->fi", R[:, r], origin_in_body(r))
    cols.append(root_pos * scale)
    for i in order:
        if i == r:
            local = R[:, r]
        else:
            p = joints[parent_joint[i]]["parent"]
            local = np.einsum("fji,fjk->fik", R[:, p], R[:, i])
        cols.append(_zxy_euler(local))
    data = np.concatenate(cols, axis=1)
    lines.append("MOTION")
    lines.append(f"Frames: {frames}")
    lines.append(f"Frame Time: {1.0 / rec.hz:.9g}")
    for row in data:
        lines.append(" ".join(f"{v:.6f}" for v in row))
    text = "\n".join(lines) + "\n"
    if path is not None:
        Path(path).write_text(text)
    return text


def _bvh_num(v) -> str:
    return " ".join(f"{float(x):.6f}" for x in v)


def joint_positions(rec) -> np.ndarray:
    """(frames, joints, 3) world position (m) of each joint centre of a recording, as its parent body
    carries it (CM plus the rotated anchor in the parent's frame)."""
    model = rec.model
    q = _quat_to_matrix(np.asarray(rec.orientations, float))
    com = np.asarray(rec.com_world, float)
    out = np.empty((len(rec.time), len(model["joints"]), 3))
    for j, jt in enumerate(model["joints"]):
        p = jt["parent"]
        out[:, j] = com[:, p] + q[:, p] @ np.asarray(jt["anchor_parent"], float)
    return out


# World.to_mjcf writes with this module's writer (the World layer sits below it and does not import it)
_world.register_mjcf_writer(model_to_mjcf)
