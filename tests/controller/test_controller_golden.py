"""The walking controller against 18 instants captured from the running original (cartwheel-3d on ODE 0.9).

Each golden file holds the state before one control computation and every intermediate quantity the
original computed from it. `evaluate_controller_instant` puts our WalkController into the same internal
state, runs one compute() and returns the same quantities in the same layout; every number must agree
to 1e-9 (absolute). The character and controller files are the project's own data files.
"""
import functools
import json
from pathlib import Path

import pytest

_testing = pytest.importorskip("locotest._testing", reason="built without LOCOTEST_BUILD_TESTING")

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = sorted((ROOT / "tests" / "data" / "golden").glob("*.json"))
DATA = ROOT / "python" / "locotest" / "data"
CHARACTER_FILE = {"bipv3": "bipv3.json", "instantchar": "instant.json"}
TOL = 1e-9

# (name, path in our output, path in the golden file); one test per stage and instant
STAGES = [
    ("contact_summary", ("contact_summary",), ("state_before", "contact_summary")),
    ("p0", ("behaviour_plan", "swing_start_position_P0"), None),
    ("estimate_r0", ("behaviour_plan", "estimate_r0"), None),
    ("estimate_r1", ("behaviour_plan", "estimate_r1"), None),
    ("behaviour_plan", ("behaviour_plan",), None),
    ("heading_frame", ("targets", "heading_frame_H_wxyz"), None),
    ("heading_angle", ("targets", "heading_angle"), None),
    ("com", ("targets", "com_position"), None),
    ("d", ("targets", "d"), None),
    ("v", ("targets", "v"), None),
    ("targets", ("targets",), None),
    ("ik", ("ik",), None),
    ("pd_inputs", ("pd",), None),
    ("01_pd", ("torque_stages", "01_pd"), None),
    ("02_after_bubbling", ("torque_stages", "02_after_bubbling"), None),
    ("03_gravity_compensation_terms", ("torque_stages", "03_gravity_compensation_terms"), None),
    ("04_after_gravity_compensation", ("torque_stages", "04_after_gravity_compensation"), None),
    ("05_virtual_force", ("torque_stages", "05_virtual_force"), None),
    ("06_after_virtual_force", ("torque_stages", "06_after_virtual_force"), None),
    ("07_root_and_hips", ("torque_stages", "07_root_and_hips"), None),
    ("08_final_controller_torques", ("torque_stages", "08_final_controller_torques"), None),
    ("09_applied_after_rate_limit", ("torque_stages", "09_applied_after_rate_limit"), None),
    ("applied_per_body", ("applied_per_body",), None),
]


@functools.lru_cache(maxsize=None)
def replay(name):
    path = ROOT / "tests" / "data" / "golden" / name
    char, style = path.stem.split("_")[:2]
    text = path.read_text()
    ours = _testing.evaluate_controller_instant(
        str(DATA / "characters" / CHARACTER_FILE[char]), str(DATA / "controllers" / f"{style}.json"), text
    )
    return json.loads(text), json.loads(ours)


def get(tree, path):
    for key in path:
        tree = tree[key]
    return tree


def differences(golden, ours, where=""):
    """Every leaf of `golden` that `ours` lacks or gets wrong, as (path, expected, got, error)."""
    if isinstance(golden, dict):
        if not isinstance(ours, dict):
            return [(where, "an object", ours, None)]
        out = []
        for k, v in golden.items():
            if k not in ours:
                out.append((f"{where}/{k}", v, "missing", None))
            else:
                out += differences(v, ours[k], f"{where}/{k}")
        return out
    if isinstance(golden, list):
        if not isinstance(ours, list) or len(ours) != len(golden):
            return [(where, golden, ours, None)]
        return [d for i, (g, o) in enumerate(zip(golden, ours)) for d in differences(g, o, f"{where}[{i}]")]
    numeric = isinstance(golden, (int, float)) and not isinstance(golden, bool)
    if numeric and isinstance(ours, (int, float)) and not isinstance(ours, bool):
        err = abs(ours - golden)
        return [] if err <= TOL else [(where, golden, ours, err)]
    return [] if golden == ours else [(where, golden, ours, None)]


@pytest.mark.parametrize("stage", STAGES, ids=[s[0] for s in STAGES])
@pytest.mark.parametrize("golden_file", [p.name for p in GOLDEN], ids=[p.stem for p in GOLDEN])
def test_stage_matches_original(golden_file, stage):
    name, ours_path, golden_path = stage
    golden, ours = replay(golden_file)
    diffs = differences(get(golden, golden_path or ours_path), get(ours, ours_path), "/".join(ours_path))
    report = "\n".join(f"  {p}: expected {e}, got {g}" + (f" (error {err:.3g})" if err is not None else "")
                       for p, e, g, err in diffs[:12])
    assert not diffs, f"{golden_file} {name}: {len(diffs)} differences beyond {TOL}:\n{report}"


@pytest.mark.parametrize("golden_file", [p.name for p in GOLDEN], ids=[p.stem for p in GOLDEN])
def test_character_masses_match_the_recorded_run(golden_file):
    golden, ours = replay(golden_file)
    for body in golden["state_before"]["bodies"]:
        assert ours["body_masses"][body["name"]] == pytest.approx(body["mass"], abs=TOL), body["name"]


def test_all_eighteen_instants_are_present():
    assert len(GOLDEN) == 18
    assert {p.stem.split("_")[0] for p in GOLDEN} == {"bipv3", "instantchar"}
