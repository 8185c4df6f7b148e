"""Characters of other proportions: the original editor's procedural figure as a function.

The original editor (cartwheel-3d's BasicEditor) builds its default figure, ``instant``, from proportions
measured in *head units* (0.2286 m), with masses from solids of 900 kg/m³. ``make_character`` applies the same
construction rules to other proportions::

    import locotest
    spec = locotest.make_character(height=1.5, thigh=1.1, path="short_long_thighs.json")
    w = locotest.World("ode")
    c = w.add_character("short_long_thighs.json", controller="normal")   # gains rescaled by the mass ratio

With the default parameters the result is the shipped ``instant`` file, figure for figure (to 1e-9; a test
checks it). The rules, all lengths in head units h unless a unit is given:

* vertical chain from the sole: foot 0.2 (the ankle on the top face of the foot box), shin 1.976, thigh 1.824
  (the knee at 52 % of the 3.8 from ankle to hip), trunk 2.66 from hip to neck (waist at 17 %, chest at 58.5 %),
  head centre 0.6 above the neck; the soles start 7 mm above the ground;
* boxes: pelvis 1.1 x 1.5 (hip to waist) x 0.66, from a quarter of hip-to-waist below the hips to a quarter
  above the waist; lower back 0.98 x (waist to chest) x 0.686; torso 1.4 x 1.2 (chest to neck) x 0.84, its top
  at the neck; foot 0.45 x 0.2 x 0.75 with the ankle 39 % of its length from the heel; toes 0.45 x 0.132 x
  0.25 in front of the foot, 3 mm above the sole;
* limbs: capsules between their joints, radius 0.175 (upper arm), 0.14 (forearm), 0.2 (thigh), 0.165 (shin);
  shoulders 0.728 out from the spine at 64 % of the torso's half height above its centre; the arm is 2.7
  from shoulder to wrist, the elbow at the editor's 0.44444444 of it; hips 0.33 out;
* head: an ellipsoid of semi-axes 0.45, 0.55, 0.5 for the mass, a sphere of the smallest for collisions;
* masses: density x the volume of the nominal solid (the box, the ellipsoid, a cylinder of the limb's radius
  and its full joint-to-joint length); inertias: the solid's own, x3 for the pelvis, feet and toes; the limbs'
  moments first raised to 0.01 kg m² and then x3 (arms) or x4 (legs);
* joints, joint limits, contact and stop softness: those of ``instant``;
* every figure is written to 12 significant digits, as the shipped files are; so the default parameters give
  ``instant`` bit for bit, and the same walk.

The proportion parameters are ratios to ``instant``'s segments (1 = instant). ``height`` fixes the head unit:
h = height / (the figure's height in head units), so a figure with longer legs and the same height has a
shorter head unit. The 7 mm start clearance and the 3 mm toe lift are in metres and do not scale.
"""
from __future__ import annotations

import copy
import json
import math
import numbers
import os
from pathlib import Path
from typing import Any

__all__ = ["make_character", "character_parameters", "INSTANT_HEIGHT", "HEAD_UNIT", "BOUNDS"]

HEAD_UNIT = 0.2286          # m, instant's head unit
DENSITY = 900.0             # kg/m^3, the editor's nominal solids
INERTIA_FLOOR = 0.01        # kg m^2, the editor's floor of a limb's moments (before the limb scaling)
START_CLEARANCE = 0.007     # m, soles above the ground in the construction pose
TOE_LIFT = 0.003            # m, the toe box's bottom above the sole plane
ELBOW_FRACTION = 0.44444444  # the editor's (rounded) elbow position along shoulder-to-wrist
FIGURES = 12                # significant digits of every figure written

# head units
_FOOT_HEIGHT, _FOOT_LENGTH, _FOOT_WIDTH, _TOE_LENGTH, _TOE_HEIGHT = 0.2, 0.75, 0.45, 0.25, 0.132
_HEEL_TO_ANKLE = 0.39       # of the foot box's length
_LEG, _KNEE_FRACTION = 3.8, 0.52
_TRUNK, _WAIST_FRACTION, _BACK_FRACTION = 2.66, 0.17, 0.415
_NECK_TO_HEAD, _HEAD_SEMI_AXES = 0.6, (0.45, 0.55, 0.5)
_PELVIS_W, _PELVIS_D, _BACK_W, _BACK_D, _TORSO_W, _TORSO_D = 1.1, 0.66, 0.98, 0.686, 1.4, 0.84
_HIP_X, _SHOULDER_X, _SHOULDER_HEIGHT = 0.33, 0.728, 0.64
_ARM = 2.7
_RADIUS = {"UpperArm": 0.175, "LowerArm": 0.14, "UpperLeg": 0.2, "LowerLeg": 0.165}
_LIMB_SCALE = {"UpperArm": 3.0, "LowerArm": 3.0, "UpperLeg": 4.0, "LowerLeg": 4.0}
_BOX_SCALE = {"pelvis": 3.0, "lowerBack": 1.0, "torso": 1.0, "Foot": 3.0, "Toes": 3.0}

# the figure's height (sole to the top of the head sphere) in head units, at instant's proportions
_INSTANT_HEIGHT_H = _FOOT_HEIGHT + _LEG + _TRUNK + _NECK_TO_HEAD + min(_HEAD_SEMI_AXES)
INSTANT_HEIGHT = _INSTANT_HEIGHT_H * HEAD_UNIT   # 1.762506 m

#: allowed ranges of the parameters, inclusive: name -> (low, high, unit or meaning). Each end, with the other
#: parameters at their defaults, builds a character that loads and stands (tests/api/test_character_generator.py);
#: combinations are checked when the character is built (its masses, inertias and sizes against the character
#: file's limits, its root above the fall height)
BOUNDS: dict[str, tuple[float, float, str]] = {
    "height": (1.2, 3.0, "m"),
    "thigh": (0.5, 2.0, "x instant's thigh"),
    "shin": (0.5, 2.0, "x instant's shin"),
    "upper_arm": (0.5, 2.0, "x instant's upper arm"),
    "forearm": (0.5, 2.0, "x instant's forearm"),
    "trunk": (0.5, 2.0, "x instant's trunk (hip to neck)"),
    "hip_width": (0.75, 2.0, "x instant's hip spacing and pelvis width"),
    "foot_length": (0.5, 2.0, "x instant's foot and toe length"),
    "foot_width": (0.5, 1.45, "x instant's foot width"),
    "density": (100.0, 3000.0, "kg/m^3"),
    "mass": (6.0, 165.0, "kg"),
}

_JOINT_LIMITS = {
    # ball: swing1, swing2, twist; hinge: limits; universal: limits_a, limits_b (instant's, unchanged)
    "spine": ([-1.6, 1.6], [-1.6, 1.6], [-1.6, 1.6]),
    "Shoulder": ([-100.0, 100.0], [-1.5, 1.5], [-100.0, 100.0]),
    "Hip": ([-1.3, 1.9], [-1.0, 1.0], [-1.0, 1.0]),
    "Elbow": [-2.7, 0.0], "Knee": [0.0, 2.5], "ToeJoint": [-0.52, 0.1],
    "Ankle": ([-0.75, 0.75], [-0.75, 0.75]),
}
_BALL_STOP = {"limit_cfm": 0.1, "limit_erp": 0.2}
_GROUND = {"friction": 2.5, "restitution": 0.35, "contact_cfm": 1e-05, "contact_erp": 0.2}
_CONTACT = {"friction": 0.8, "restitution": 0.35, "contact_cfm": 1e-05, "contact_erp": 0.2}
_FOOT_CONTACT = dict(_CONTACT, contact_cfm=0.0005)

# what a character file may hold (CharacterLimits in cpp/locotest/core/character_model.h) and the World's fall
# height (World::fall_height): a built character is checked against them before anything is written
FILE_MASS = (1e-3, 1e5)        # kg
FILE_INERTIA = (1e-8, 1e5)     # kg m^2, each principal moment
FILE_SIZE = (1e-3, 100.0)      # m, radii and box lengths
FALL_HEIGHT = 0.35             # m, a root CM below it is a fall
# the parameters a body's figures follow besides height and density (or mass)
_BODY_PARAMETERS = {"pelvis": ("hip_width", "trunk"), "lowerBack": ("trunk",), "torso": ("trunk",), "head": (),
                    "UpperArm": ("upper_arm",), "LowerArm": ("forearm",), "UpperLeg": ("thigh",),
                    "LowerLeg": ("shin",), "Foot": ("foot_length", "foot_width"), "Toes": ("foot_length", "foot_width")}


def _check(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    lo, hi, unit = BOUNDS[name]
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} = {value!r} is out of range; allowed: {lo:g} to {hi:g} ({unit})")
    return v


def character_parameters(**params: Any) -> dict[str, float]:
    """The checked parameters of a generated character, defaults filled in (see ``make_character``).

    Raises:
        ValueError: an unknown parameter, a value out of its range (the message names both), a foot wider
            than the hip spacing, or both ``density`` and ``mass``.
        TypeError: a value that is not a number.
    """
    defaults = dict(height=INSTANT_HEIGHT, thigh=1.0, shin=1.0, upper_arm=1.0, forearm=1.0, trunk=1.0,
                    hip_width=1.0, foot_length=1.0, foot_width=1.0, density=None, mass=None)
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise ValueError(f"unknown character parameter(s) {', '.join(unknown)}; expected: {', '.join(defaults)}")
    p = dict(defaults, **params)
    if p["density"] is not None and p["mass"] is not None:
        raise ValueError("give density or mass, not both "
                         f"(density = {p['density']!r} kg/m^3, mass = {p['mass']!r} kg)")
    out = {k: _check(k, v) for k, v in p.items() if v is not None}
    if "mass" not in out and "density" not in out:
        out["density"] = DENSITY
    # feet wider than the spacing of the hips overlap each other in the construction pose
    widest = _HIP_X * 2 * out["hip_width"] / _FOOT_WIDTH
    if out["foot_width"] * _FOOT_WIDTH >= 2 * _HIP_X * out["hip_width"]:
        raise ValueError(f"foot_width = {out['foot_width']:g} makes the feet wider than the hips are apart; "
                         f"allowed with hip_width = {out['hip_width']:g}: below {widest:.4g} "
                         f"(and {BOUNDS['foot_width'][0]:g} to {BOUNDS['foot_width'][1]:g})")
    return out


def _box_inertia(m: float, size: list[float], k: float) -> list[float]:
    x, y, z = size
    return [k * m * (y * y + z * z) / 12, k * m * (x * x + z * z) / 12, k * m * (x * x + y * y) / 12]


def _geometry(p: dict[str, float]) -> tuple[list[dict], list[dict], float, float]:
    """Bodies (without masses) and joints in metres; the height and the head unit."""
    height_h = (_FOOT_HEIGHT + _LEG * (_KNEE_FRACTION * p["shin"] + (1 - _KNEE_FRACTION) * p["thigh"])
                + _TRUNK * p["trunk"] + _NECK_TO_HEAD + min(_HEAD_SEMI_AXES))
    h = p["height"] / height_h
    shin = _LEG * _KNEE_FRACTION * p["shin"] * h
    thigh = _LEG * (1 - _KNEE_FRACTION) * p["thigh"] * h
    upper_arm = _ARM * ELBOW_FRACTION * p["upper_arm"] * h
    forearm = _ARM * (1 - ELBOW_FRACTION) * p["forearm"] * h
    trunk = _TRUNK * p["trunk"] * h
    foot_len, toe_len = _FOOT_LENGTH * p["foot_length"] * h, _TOE_LENGTH * p["foot_length"] * h
    foot_w = _FOOT_WIDTH * p["foot_width"] * h

    sole = START_CLEARANCE
    ankle = sole + _FOOT_HEIGHT * h
    knee = ankle + shin
    hip = knee + thigh
    waist = hip + _WAIST_FRACTION * trunk
    chest = waist + _BACK_FRACTION * trunk
    neck = chest + _BACK_FRACTION * trunk
    pelvis_y = (hip + waist) / 2
    back_y = (waist + chest) / 2
    torso_h = 1.2 * (neck - chest)
    torso_y = neck - torso_h / 2
    head_y = neck + _NECK_TO_HEAD * h
    shoulder_y = torso_y + _SHOULDER_HEIGHT * torso_h / 2
    shoulder_x = _SHOULDER_X * h
    hip_x = _HIP_X * p["hip_width"] * h
    foot_y = sole + _FOOT_HEIGHT * h / 2
    foot_z = (0.5 - _HEEL_TO_ANKLE) * foot_len
    toe_y = sole + TOE_LIFT + _TOE_HEIGHT * h / 2
    toe_z = foot_z + foot_len / 2 + toe_len / 2

    def box(name, pos, size, kind):
        return dict(name=name, position=pos, kind="box", size=size, scale=_BOX_SCALE[kind])

    def limb(name, pos, length, axis):
        part = name[1:]
        return dict(name=name, position=pos, kind="limb", length=length, radius=_RADIUS[part] * h, axis=axis,
                    scale=_LIMB_SCALE[part])

    bodies = [
        box("pelvis", [0.0, pelvis_y, 0.0], [_PELVIS_W * p["hip_width"] * h, 1.5 * (waist - hip), _PELVIS_D * h],
            "pelvis"),
        box("lowerBack", [0.0, back_y, 0.0], [_BACK_W * h, chest - waist, _BACK_D * h], "lowerBack"),
        box("torso", [0.0, torso_y, 0.0], [_TORSO_W * h, torso_h, _TORSO_D * h], "torso"),
        dict(name="head", position=[0.0, head_y, 0.0], kind="head", semi_axes=[a * h for a in _HEAD_SEMI_AXES]),
    ]
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(limb(side + "UpperArm", [s * (shoulder_x + upper_arm / 2), shoulder_y, 0.0], upper_arm, 0))
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(limb(side + "LowerArm", [s * (shoulder_x + upper_arm + forearm / 2), shoulder_y, 0.0],
                           forearm, 0))
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(limb(side + "UpperLeg", [s * hip_x, (hip + knee) / 2, 0.0], thigh, 1))
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(limb(side + "LowerLeg", [s * hip_x, (knee + ankle) / 2, 0.0], shin, 1))
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(box(side + "Foot", [s * hip_x, foot_y, foot_z], [foot_w, _FOOT_HEIGHT * h, foot_len], "Foot"))
    for side in "lr":
        s = 1.0 if side == "l" else -1.0
        bodies.append(box(side + "Toes", [s * hip_x, toe_y, toe_z], [foot_w, _TOE_HEIGHT * h, toe_len], "Toes"))

    def ball(name, parent, child, ap, ac, swing1, twist, limits):
        return dict(name=name, type="ball", parent=parent, child=child, anchor_parent=ap, anchor_child=ac,
                    swing1_axis=swing1, twist_axis=twist, swing1_limits=list(limits[0]),
                    swing2_limits=list(limits[1]), twist_limits=list(limits[2]), **_BALL_STOP)

    def hinge(name, parent, child, ap, ac, axis, limits):
        return dict(name=name, type="hinge", parent=parent, child=child, anchor_parent=ap, anchor_child=ac,
                    axis=axis, limits=list(limits))

    y_, x_, z_ = [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    joints = [
        ball("pelvis_lowerback", "pelvis", "lowerBack", [0.0, waist - pelvis_y, 0.0], [0.0, waist - back_y, 0.0],
             x_, z_, _JOINT_LIMITS["spine"]),
        ball("lowerback_torso", "lowerBack", "torso", [0.0, chest - back_y, 0.0], [0.0, chest - torso_y, 0.0],
             x_, z_, _JOINT_LIMITS["spine"]),
        ball("torso_head", "torso", "head", [0.0, neck - torso_y, 0.0], [0.0, neck - head_y, 0.0],
             x_, z_, _JOINT_LIMITS["spine"]),
    ]
    for side, s in (("l", 1.0), ("r", -1.0)):
        joints.append(ball(side + "Shoulder", "torso", side + "UpperArm", [s * shoulder_x, shoulder_y - torso_y, 0.0],
                           [-s * upper_arm / 2, 0.0, 0.0], z_, x_, _JOINT_LIMITS["Shoulder"]))
    for side, s in (("l", 1.0), ("r", -1.0)):
        joints.append(hinge(side + "Elbow", side + "UpperArm", side + "LowerArm", [s * upper_arm / 2, 0.0, 0.0],
                            [-s * forearm / 2, 0.0, 0.0], [0.0, s, 0.0], _JOINT_LIMITS["Elbow"]))
    for side, s in (("l", 1.0), ("r", -1.0)):
        joints.append(ball(side + "Hip", "pelvis", side + "UpperLeg", [s * hip_x, hip - pelvis_y, 0.0],
                           [0.0, thigh / 2, 0.0], x_, z_, _JOINT_LIMITS["Hip"]))
    for side in "lr":
        joints.append(hinge(side + "Knee", side + "UpperLeg", side + "LowerLeg", [0.0, -thigh / 2, 0.0],
                            [0.0, shin / 2, 0.0], x_, _JOINT_LIMITS["Knee"]))
    for side, s in (("l", 1.0), ("r", -1.0)):
        joints.append(dict(name=side + "Ankle", type="universal", parent=side + "LowerLeg", child=side + "Foot",
                           anchor_parent=[0.0, -shin / 2, 0.0], anchor_child=[0.0, ankle - foot_y, -foot_z],
                           axis_a=[0.0, 0.0, s], axis_b=x_, limits_a=list(_JOINT_LIMITS["Ankle"][0]),
                           limits_b=list(_JOINT_LIMITS["Ankle"][1])))
    for side in "lr":
        joints.append(hinge(side + "ToeJoint", side + "Foot", side + "Toes", [0.0, toe_y - foot_y, foot_len / 2],
                            [0.0, 0.0, -toe_len / 2], x_, _JOINT_LIMITS["ToeJoint"]))
    return bodies, joints, height_h * h, h


def _volume(b: dict) -> float:
    if b["kind"] == "box":
        x, y, z = b["size"]
        return x * y * z
    if b["kind"] == "head":
        a, bb, c = b["semi_axes"]
        return 4.0 / 3.0 * math.pi * a * bb * c
    return math.pi * b["radius"] ** 2 * b["length"]


def _body(b: dict, density: float) -> dict:
    m = density * _volume(b)
    zero = [0.0, 0.0, 0.0]
    if b["kind"] == "box":
        inertia = _box_inertia(m, b["size"], b["scale"])
        shapes = [dict(type="box", center=zero, size=list(b["size"]))]
    elif b["kind"] == "head":
        a, bb, c = b["semi_axes"]
        inertia = [m * (bb * bb + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + bb * bb) / 5]
        shapes = [dict(type="sphere", center=zero, radius=min(b["semi_axes"]))]
    else:
        r, length, axis = b["radius"], b["length"], b["axis"]
        across = m * (3 * r * r + length * length) / 12
        inertia = [across, across, across]
        inertia[axis] = m * r * r / 2
        inertia = [b["scale"] * max(i, INERTIA_FLOOR) for i in inertia]
        p1, p2 = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        p1[axis], p2[axis] = -(length / 2 - r), length / 2 - r
        shapes = [dict(type="capsule", p1=p1, p2=p2, radius=r)]
    contact = _FOOT_CONTACT if b["name"][1:] in ("Foot", "Toes") else _CONTACT
    return dict(name=b["name"], mass=m, inertia=inertia, position=list(b["position"]), **contact, shapes=shapes)


def _rounded(x: Any) -> Any:
    """Every figure to 12 significant digits, as the shipped files are written."""
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    if isinstance(x, float):
        return float(f"{x:.{FIGURES}g}")
    return x


def _spec(p: dict[str, float]) -> dict:
    geometry, joints, height, _ = _geometry(p)
    volume = sum(_volume(b) for b in geometry)
    density = p["density"] if "density" in p else p["mass"] / volume
    lo, hi, _ = BOUNDS["density"]
    if not lo <= density <= hi:
        raise ValueError(f"mass = {p['mass']:g} kg needs a density of {density:.4g} kg/m^3 at these proportions; "
                         f"allowed: {lo * volume:.4g} to {hi * volume:.4g} kg here (densities {lo:g} to {hi:g})")
    bodies = _rounded([_body(b, density) for b in geometry])
    _check_buildable(p, bodies)
    return _rounded(dict(format="locotest-character", version=1, root="pelvis",
                         root_position=list(bodies[0]["position"]), height=height,
                         quirks={"ball_swing2_high_from_swing1": True, "universal_axes_reversed": True},
                         ground=dict(_GROUND), bodies=bodies, joints=joints))


def _check_buildable(p: dict[str, float], bodies: list[dict]) -> None:
    """Raises ValueError, naming the parameters, if the figure's masses, inertias or sizes are outside what a
    character file may hold, or its root starts at or below the fall height."""
    scale = ["height", "mass" if "mass" in p else "density"]

    def given(names) -> str:
        return ", ".join(f"{k} = {p[k]:g}" for k in names)

    for i, b in enumerate(bodies):
        own = _BODY_PARAMETERS[b["name"] if b["name"] in _BODY_PARAMETERS else b["name"][1:]]
        figures = [("mass", b["mass"], FILE_MASS, "kg", scale + list(own))]
        figures += [(f"inertia[{k}]", v, FILE_INERTIA, "kg m^2", scale + list(own)) for k, v in enumerate(b["inertia"])]
        for sh in b["shapes"]:
            sizes = sh["size"] if sh["type"] == "box" else [sh["radius"]]
            figures += [("a shape size", v, FILE_SIZE, "m", ["height"] + list(own)) for v in sizes]
        for what, v, (lo, hi), unit, names in figures:
            if not lo <= v <= hi:
                side = "below" if v < lo else "above"
                raise ValueError(f"{given(names)} give body {b['name']!r} {what} {v:.3g} {unit}, {side} the "
                                 f"{lo if v < lo else hi:g} {unit} a character file allows (bodies[{i}].{what.split()[-1]}); "
                                 f"change {' or '.join(names)}")
    root = bodies[0]["position"][1]
    if root <= FALL_HEIGHT:
        names = ["height", "thigh", "shin", "trunk"]
        raise ValueError(f"{given(names)} put the root (pelvis) {root:.3g} m above the ground at the start, not "
                         f"above the fall height {FALL_HEIGHT:g} m: the character would start fallen; raise "
                         f"height, thigh or shin, or lower trunk")


def _instant_mass() -> float:
    return sum(b["mass"] for b in _spec(character_parameters())["bodies"])


def make_character(path: str | os.PathLike | None = None, *, name: str = "generated",
                   height: float = INSTANT_HEIGHT, thigh: float = 1.0, shin: float = 1.0, upper_arm: float = 1.0,
                   forearm: float = 1.0, trunk: float = 1.0, hip_width: float = 1.0, foot_length: float = 1.0,
                   foot_width: float = 1.0, density: float | None = None, mass: float | None = None) -> dict:
    """A character of the given proportions, built by the original editor's rules (module docstring).

    Args:
        path: where to write the character file (JSON); None writes nothing. ``World.add_character`` takes
            the path.
        name: the character's name in the file.
        height: standing height, sole to the top of the head (m); it fixes the head unit. Default: instant's
            1.762506 m.
        thigh, shin, upper_arm, forearm, trunk: segment lengths as ratios to instant's (trunk: hip to neck).
        hip_width: the hip spacing and the pelvis width, as a ratio to instant's.
        foot_length, foot_width: the foot (and toe) box, as ratios to instant's.
        density: kg/m³ of every nominal solid (default 900); or
        mass: the total mass (kg), which sets the density instead.

    Returns:
        The character file's content as a dict (the ``locotest-character`` format, docs/character_format.md),
        with a ``generator`` block: the parameters and ``reference_mass``, the mass of ``instant``, which the
        World uses to rescale a style's gains by the mass ratio (``World.add_character(gain_scale=...)``).

    Raises:
        ValueError: a parameter out of its range (``locotest.character_generator.BOUNDS``; the message names
            the parameter and the range), a foot wider than the hip spacing, both density and mass.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    given = dict(height=height, thigh=thigh, shin=shin, upper_arm=upper_arm, forearm=forearm, trunk=trunk,
                 hip_width=hip_width, foot_length=foot_length, foot_width=foot_width, density=density, mass=mass)
    p = character_parameters(**given)
    spec = _spec(p)
    total = sum(b["mass"] for b in spec["bodies"])
    shown = ", ".join(f"{k} {v:g}" for k, v in p.items())
    out = {"format": spec.pop("format"), "version": spec.pop("version"), "name": name,
           "description": f"generated by locotest.make_character ({shown}); total mass {total:.3f} kg",
           **spec,
           "generator": {"version": 1, "parameters": p, "reference_mass": _instant_mass()}}
    if path is not None:
        Path(path).write_text(json.dumps(out, indent=1) + "\n")
    return copy.deepcopy(out)


# -- gains for a character of other proportions --------------------------------------------------------------

GAIN_RULES = ("editor", "proportional")


def scale_gains(controller: dict, factor: float, rule: str = "editor") -> dict:
    """A copy of a controller file's content with its PD gains rescaled for a character ``factor`` times as
    heavy as the one the style was authored on.

    The original editor does this when it rebuilds its character under a running controller, with the ratio
    of the new total mass to the old one. ``rule="editor"`` is its rule: every joint but the toe joints gets
    kp x factor and kd = 2 sqrt(kp) of the new kp; the root's gains and every torque limit stay.
    ``rule="proportional"`` scales kp and kd alike by ``factor`` (same joints), which keeps the style's
    damping at factor 1.

    Raises:
        ValueError: a factor that is not a positive finite number, an unknown rule.
    """
    if isinstance(factor, bool) or not isinstance(factor, numbers.Real) or not (math.isfinite(factor)
                                                                                and factor > 0):
        raise ValueError(f"gain factor must be a positive finite number, got {factor!r}")
    if rule not in GAIN_RULES:
        raise ValueError(f"unknown gain rule {rule!r}; expected one of: {', '.join(GAIN_RULES)}")
    out = copy.deepcopy(controller)
    for joint, g in out["gains"].items():
        if joint == "root" or joint.endswith("ToeJoint"):
            continue
        g["kp"] = g["kp"] * factor
        g["kd"] = 2.0 * math.sqrt(g["kp"]) if rule == "editor" else g["kd"] * factor
    return out


def mass_ratio(character: dict) -> float:
    """The total mass of a character file over its ``generator.reference_mass`` (1 for a file that has none)."""
    ref = character.get("generator", {}).get("reference_mass")
    if ref is None:
        return 1.0
    return sum(b["mass"] for b in character["bodies"]) / float(ref)
