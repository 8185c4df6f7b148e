"""Write locotest character files from the reference transcriptions of the original characters.

Usage: python tools/convert_characters.py REFERENCE_DIR OUT_DIR

REFERENCE_DIR holds character_bipv3.json and character_instant.json (the transcriptions of the
original cartwheel-3d characters); OUT_DIR receives bipv3.json and instant.json in locotest's own
character format (docs/character_format.md). The project ships the output; nothing reads the
reference at build, run or test time.
"""
import json
import sys
from pathlib import Path


def shape(s):
    if s["type"] == "capsule":
        return {"type": "capsule", "p1": s["point1"], "p2": s["point2"], "radius": s["radius"]}
    if s["type"] == "box":
        c1, c2 = s["corner1"], s["corner2"]
        return {"type": "box", "center": [(a + b) / 2 for a, b in zip(c1, c2)],
                "size": [abs(b - a) for a, b in zip(c1, c2)]}
    if s["type"] == "sphere":
        return {"type": "sphere", "center": s["center"], "radius": s["radius"]}
    raise ValueError(s["type"])


def joint(j):
    out = {"name": j["name"], "type": j["type"], "parent": j["parent"], "child": j["child"],
           "anchor_parent": j["pos_in_parent"], "anchor_child": j["pos_in_child"]}
    if j["type"] == "hinge":
        out["axis"] = j["axis"]
        out["limits"] = [j["limits"]["min"], j["limits"]["max"]]
    elif j["type"] == "universal":
        lim = j["limits"]
        out["axis_a"] = j["parent_axis_a"]
        out["axis_b"] = j["child_axis_b"]
        out["limits_a"] = [lim["a_min"], lim["a_max"]]
        out["limits_b"] = [lim["b_min"], lim["b_max"]]
    elif j["type"] == "ball":
        lim = j["limits_as_specified"]
        out["swing1_axis"] = j["swing_axis1_in_parent"]
        out["twist_axis"] = j["twist_axis_in_child"]
        out["swing1_limits"] = [lim["swing1_min"], lim["swing1_max"]]
        out["swing2_limits"] = [lim["swing2_min"], lim["swing2_max"]]
        out["twist_limits"] = [lim["twist_min"], lim["twist_max"]]
        motor = j["ode_amotor_euler"]
        out["limit_cfm"] = motor["stop_cfm"]
        out["limit_erp"] = motor["stop_erp"]
    return out


def convert(ref, name, description):
    bodies = []
    for b in ref["bodies"]:
        bodies.append({
            "name": b["name"], "mass": b["mass"], "inertia": b["inertia_principal_diag"],
            "position": b["initial_position_identity_pose"],
            "friction": b["friction_coefficient"], "restitution": b["restitution_coefficient"],
            "contact_cfm": b["contact_soft_cfm"], "contact_erp": b["contact_soft_erp"],
            "shapes": [shape(s) for s in b["collision_shapes"]],
        })
    root = next(b for b in ref["bodies"] if b["name"] == ref.get("root_body", "pelvis"))
    g = ref["ground"]
    out = {
        "format": "locotest-character", "version": 1, "name": name, "description": description,
        "root": root["name"],
        "root_position": root.get("specified_initial_position", root["initial_position_identity_pose"]),
        "height": ref["derived"]["height_identity_pose"],
        "quirks": {"ball_swing2_high_from_swing1": True, "universal_axes_reversed": True},
        "ground": {"friction": g["friction_coefficient"], "restitution": g["restitution_coefficient"],
                   "contact_cfm": g["contact_soft_cfm"], "contact_erp": g["contact_soft_erp"]},
        "bodies": bodies,
        "joints": [joint(j) for j in ref["joints"]],
    }
    st = ref.get("initial_state_walking")
    if st and st.get("source_file"):
        r = st["root"]
        out["start_state"] = {
            "description": "the original's recorded walking state, right after a change to left stance",
            "heading": st["heading_applied_on_load"],
            "root": {"position": r["position"], "orientation": r["orientation_wxyz"],
                     "velocity": r["velocity"], "angular_velocity": r["angular_velocity"]},
            "joints": {j["joint"]: {"rotation": j["relative_orientation_wxyz"],
                                    "angular_velocity": j["relative_angular_velocity_in_parent"]}
                       for j in st["joints_breadth_first"]},
        }
    return out


def main():
    ref_dir, out_dir = Path(sys.argv[1]), Path(sys.argv[2])
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [("character_bipv3.json", "bipv3", "BipV3, the original's hand-built character"),
            ("character_instant.json", "instant",
             "InstantChar, the original editor's default character, on which the styles were authored")]
    for src, name, desc in jobs:
        data = convert(json.loads((ref_dir / src).read_text()), name, desc)
        (out_dir / f"{name}.json").write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
