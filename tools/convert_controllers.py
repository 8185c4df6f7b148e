#!/usr/bin/env python3
"""Writes the nine LocoTest walking styles as locotest controller files.

Reads the reference transcription of the cartwheel-3d BipV3 controllers (one JSON: per style its
`control_params`, `states[].trajectories` and `swing_foot_delta`) and writes one file per study style into
python/locotest/data/controllers/<name>.json, in the format of docs/controller_format.md.
Figures are copied unchanged; only the layout changes.

Usage:
    python tools/convert_controllers.py PATH/TO/controllers_bipv3.json [--out DIR] [--check]

--check compares the files that would be written with those on disk and exits 1 on a difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

FORMAT = "locotest-controller/1"
REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "python" / "locotest" / "data" / "controllers"

# the study's styles in the study's order (13.2), as the package's record of the original lists them
STUDY_STYLES = list(json.loads((REPO / "python" / "locotest" / "data" / "original.json").read_text())["styles"]["instant"])

DESCRIPTIONS = {
    "inplace": "Neutral stepping on the spot: constant targets, no strength ramps, no swing-foot deltas.",
    "normal": "The reference walk: strength ramps on the swing leg, speed-scaled ankle and spine curves, "
    "arm-swing feedback on the shoulders.",
    "happy": "Bouncy walk with a high knee lift, big arm swing and a long forward swing-foot delta.",
    "sneak": "Cartoon sneak: high, long steps with the upper body held low.",
    "chicken": "Chicken walk: short steps with the swing foot pulled back and lifted.",
    "drunken": "Drunken walk: wide steps and a swaying upper body.",
    "jump": "Jumpy walk in a crouch: an early, high swing-foot lift.",
    "snake": "Snake walk: a weaving upper body and a fast step.",
    "wire": "Walking backwards as on a wire: narrow steps with a coronal swing-foot delta.",
}


def fail(msg: str) -> None:
    sys.exit(f"convert_controllers: {msg}")


def knots(curve) -> list:
    """A reference knot list (or null) as [[t, value], ...]."""
    if curve is None:
        return []
    return [[float(t), float(v)] for t, v in curve]


def convert_component(c: dict, where: str) -> dict:
    out = {"axis": [float(a) for a in c["axis"]], "reverse_on_stance": c["reverse_on_stance"], "base": knots(c["base"])}
    if c.get("d_scale"):
        out["d_scale"] = knots(c["d_scale"])
    if c.get("v_scale"):
        out["v_scale"] = knots(c["v_scale"])
    fb = c.get("feedback")
    if fb is not None:
        if fb.get("type", "linear") != "linear":
            fail(f"{where}: only linear feedback exists in the controller, got {fb.get('type')!r}")
        out["feedback"] = {
            "projection_axis": [float(a) for a in fb["projection_axis"]],
            "cd": float(fb["cd"]),
            "cv": float(fb["cv"]),
            "d_limits": [float(x) for x in fb["d_limits"]],
            "v_limits": [float(x) for x in fb["v_limits"]],
        }
    return out


def convert_style(study: str, params: dict, style: dict, engine_defaults: dict) -> dict:
    where = f"{study} ({params['file']})"
    if style.get("proxy_class") != "IKVMCController":
        fail(f"{where}: expected an IKVMCController style, got {style.get('proxy_class')!r}")
    if len(style["states"]) != 1:
        fail(f"{where}: expected exactly one FSM state, got {len(style['states'])}")
    state = style["states"][0]
    for key, want in (("next_state_index", 0), ("transition_on", "FOOT_CONTACT"), ("stance", "REVERSE")):
        if state[key] != want:
            fail(f"{where}: state field {key} is {state[key]!r}; the controller supports only {want!r}")
    for key in ("d_traj_x", "d_traj_z", "v_traj_x", "v_traj_z"):
        if state[key] is not None:
            fail(f"{where}: state field {key} is set; the controller has no d/v reference curves")
    if state["external_forces"]:
        fail(f"{where}: the state carries external forces; the controller has none")
    if float(engine_defaults.get("root_predictive_torque_scale", 0.0)) != 0.0:
        fail("the root predictive torque scale is not 0; the controller does not implement that term")

    gains = {}
    for joint, cp in style["control_params"].items():
        gains[joint] = {
            "kp": float(cp["kp"]),
            "kd": float(cp["kd"]),
            "torque_limit": float(cp["torque_limit"]),
            "scale": [float(s) for s in cp["scale"]],
        }
    if "root" not in gains:
        fail(f"{where}: no root control parameters")
    # root first, then the joints in the file's order
    gains = {"root": gains.pop("root"), **gains}

    trajectories = []
    for i, t in enumerate(state["trajectories"]):
        tw = f"{where}: trajectories[{i}] ({t['joint']})"
        trajectories.append(
            {
                "joint": t["joint"],
                "frame": t["frame"],
                "strength": knots(t["strength"]),
                "components": [convert_component(c, tw) for c in t["components"]],
            }
        )

    delta = style.get("swing_foot_delta") or {}
    return {
        "format": FORMAT,
        "name": study,
        "description": DESCRIPTIONS[study],
        "origin": f"cartwheel-3d BipV3 style {params['file']} ({style.get('source_file', '?')}); "
        "stance-hip damping and maximum velocity are the original loader's defaults; "
        "defaults are the LocoTest study's requests",
        "defaults": {
            "speed": float(params["desired_sagittal_speed"]),
            "sideways_speed": float(params["desired_coronal_speed"]),
            "cycle_duration": float(params["step_duration"]),
            "step_width": float(params["step_width"]),
            "heading": float(params["heading"]),
            "step_height": 0.0,
        },
        "state_duration": float(state["duration_in_file"]),
        "stance_hip": {
            "damping": float(style["stance_hip_damping"]),
            "max_velocity": float(style["stance_hip_max_velocity"]),
        },
        "gains": gains,
        "trajectories": trajectories,
        "swing_foot_delta": {k: knots(delta.get(k)) for k in ("sagittal", "coronal", "height")},
    }


def _flat_list(obj) -> bool:
    """A list of numbers, or a list of lists of numbers (a knot list)."""
    if not isinstance(obj, list):
        return False
    return all(not isinstance(x, (dict, list)) for x in obj) or all(
        isinstance(x, list) and all(not isinstance(y, (dict, list)) for y in x) for x in obj
    )


def dump(obj, indent: int = 0) -> str:
    """JSON with objects broken over lines and number lists (vectors, knot lists) kept on one line."""
    pad = "  " * indent
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        if indent >= 2 and all(not isinstance(v, (dict, list)) or _flat_list(v) for v in obj.values()):
            one_line = "{" + ", ".join(f"{json.dumps(k)}: {dump(v)}" for k, v in obj.items()) + "}"
            if len(one_line) <= 100:
                return one_line
        items = [f'{pad}  {json.dumps(k)}: {dump(v, indent + 1)}' for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list):
        if _flat_list(obj):
            return json.dumps(obj)
        return "[\n" + ",\n".join(f"{pad}  {dump(x, indent + 1)}" for x in obj) + "\n" + pad + "]"
    return json.dumps(obj)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference", type=Path, help="the reference controllers JSON (controllers_bipv3.json)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    ap.add_argument("--check", action="store_true", help="compare with the files on disk instead of writing")
    args = ap.parse_args()

    ref = json.loads(args.reference.read_text())
    study = ref["locotest_study"]
    if sorted(study) != sorted(STUDY_STYLES):
        fail(f"expected the study styles {STUDY_STYLES}, got {sorted(study)}")
    engine_defaults = ref.get("engine_defaults_not_in_files", {})

    stale = []
    for name in STUDY_STYLES:
        params = study[name]
        style = ref["styles"][params["file"]]
        text = dump(convert_style(name, params, style, engine_defaults)) + "\n"
        path = args.out / f"{name}.json"
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(str(path))
            continue
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    if stale:
        print("out of date: " + ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
