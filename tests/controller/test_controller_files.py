"""The nine style files and the controller-file loader: contents, and precise error messages."""
import copy
import json
from pathlib import Path

import pytest

_testing = pytest.importorskip("locotest._testing", reason="built without LOCOTEST_BUILD_TESTING")

ROOT = Path(__file__).resolve().parents[2]
CONTROLLERS = ROOT / "python" / "locotest" / "data" / "controllers"
CHARACTERS = ROOT / "python" / "locotest" / "data" / "characters"

# the LocoTest study's requests (speed m/s, cycle duration s, step width m) and each file's own step duration
STUDY = {
    "inplace": (0.0, 0.6, 0.12, 0.6),
    "normal": (1.0, 0.6, 0.12, 0.6),
    "happy": (2.0, 0.5, 0.1, 0.71),
    "sneak": (1.5, 0.6, 0.14, 0.77),
    "chicken": (2.5, 0.5, 0.12, 0.6),
    "drunken": (0.5, 0.6, 0.2, 0.84),
    "jump": (1.0, 0.5, 0.15, 0.6),
    "snake": (3.0, 0.5, 0.13, 0.6),
    "wire": (-1.0, 0.6, 0.1, 0.72),
}
JOINTS = {"pelvis_lowerback", "lowerback_torso", "torso_head", "lShoulder", "rShoulder", "lElbow", "rElbow", "lHip",
          "rHip", "lKnee", "rKnee", "lAnkle", "rAnkle", "lToeJoint", "rToeJoint"}


def test_exactly_the_nine_study_styles_ship():
    assert sorted(p.stem for p in CONTROLLERS.glob("*.json")) == sorted(STUDY)


@pytest.mark.parametrize("name", sorted(STUDY))
def test_style_file_contents(name):
    s = _testing._load_controller(str(CONTROLLERS / f"{name}.json"))
    speed, cycle, width, file_duration = STUDY[name]
    assert s["name"] == name
    assert s["defaults"] == {"speed": speed, "sideways_speed": 0.0, "cycle_duration": cycle, "step_width": width,
                             "heading": 0.0, "step_height": 0.0}
    assert s["state_duration"] == file_duration
    assert (s["stance_hip_damping"], s["stance_hip_max_velocity"]) == (25.0, 4.0)
    assert set(s["gain_joints"]) == JOINTS
    assert len(s["trajectories"]) == 15 and s["trajectories"][0] == "root"


@pytest.mark.parametrize("name", sorted(STUDY))
@pytest.mark.parametrize("character", ["bipv3", "instant"])
def test_every_style_binds_to_both_characters(name, character):
    text = (CONTROLLERS / f"{name}.json").read_text()
    assert _testing._bind_controller(str(CHARACTERS / f"{character}.json"), text) == 15


def test_figures_carried_over_exactly():
    happy = json.loads((CONTROLLERS / "happy.json").read_text())
    assert happy["swing_foot_delta"]["sagittal"] == [[0.0, 0.0], [0.5, 0.430555555556], [1.0, 0.0]]
    assert happy["gains"]["lKnee"] == {"kp": 300.0, "kd": 35.0, "torque_limit": 1000.0, "scale": [1.0, 1.0, 1.0]}
    normal = json.loads((CONTROLLERS / "normal.json").read_text())
    shoulder = next(t for t in normal["trajectories"] if t["joint"] == "SWING_Shoulder")
    assert shoulder["components"][2]["feedback"]["cv"] == 0.1
    assert normal["gains"]["rShoulder"]["scale"] == [0.3, 1.0, 1.0]


# --- loader errors: each names the file, the field path and what was expected --------------------------------

def _normal():
    return json.loads((CONTROLLERS / "normal.json").read_text())


def _edit(fn):
    doc = _normal()
    fn(doc)
    return json.dumps(doc)


BAD = [
    ("unknown top-level field", lambda d: d.update(gain={}), "gain", "unknown field"),
    ("wrong format tag", lambda d: d.update(format="locotest-controller/0"), "format", "expected"),
    ("missing gains", lambda d: d.pop("gains"), "gains", "missing required field"),
    ("wrong type", lambda d: d["gains"]["lHip"].update(kp="300"), "gains.lHip.kp", "expected a number, got string"),
    ("non-positive gain", lambda d: d["gains"]["lKnee"].update(kd=0.0), "gains.lKnee.kd", "expected a positive number"),
    ("non-positive limit", lambda d: d["gains"]["root"].update(torque_limit=-1.0), "gains.root.torque_limit",
     "expected a positive number"),
    ("negative scale", lambda d: d["gains"]["lAnkle"].update(scale=[1.0, -0.2, 0.2]), "gains.lAnkle.scale[1]",
     "expected a scale >= 0"),
    ("unknown gains field", lambda d: d["gains"]["lHip"].update(ki=1.0), "gains.lHip.ki", "unknown field"),
    ("gains by stance role", lambda d: d["gains"].update(STANCE_Hip=d["gains"]["lHip"]), "gains.STANCE_Hip",
     "expected a literal joint name"),
    ("unknown joint", lambda d: d["trajectories"][3].update(joint="STANCE_Kne"), "trajectories[3].joint",
     "resolves to \"lKne\""),
    ("duplicate trajectory", lambda d: d["trajectories"].append(copy.deepcopy(d["trajectories"][3])),
     "trajectories[15].joint", "expected one trajectory per joint"),
    ("bad frame", lambda d: d["trajectories"][4].update(frame="world"), "trajectories[4].frame",
     "expected \"parent\" or \"character\""),
    ("axis not unit", lambda d: d["trajectories"][0]["components"][2].update(axis=[1.0, 0.1, 0.0]),
     "trajectories[0].components[2].axis", "expected a unit axis"),
    ("axis wrong length", lambda d: d["trajectories"][0]["components"][2].update(axis=[1.0, 0.0]),
     "trajectories[0].components[2].axis", "expected an array of 3 numbers"),
    ("knots not sorted", lambda d: d["trajectories"][4]["components"][0].update(base=[[0.5, 0.1], [0.3, 0.0]]),
     "trajectories[4].components[0].base[1][0]", "expected knots sorted by non-decreasing t"),
    ("phase outside [0, 1]", lambda d: d["trajectories"][1].update(strength=[[0.2, 0.2], [1.4, 1.0]]),
     "trajectories[1].strength[1][0]", "expected a phase in [0, 1]"),
    ("negative strength", lambda d: d["trajectories"][1].update(strength=[[0.2, -0.2]]),
     "trajectories[1].strength[0][1]", "expected a strength >= 0"),
    ("knot not a pair", lambda d: d["trajectories"][4]["components"][0].update(base=[[0.5, 0.1, 2.0]]),
     "trajectories[4].components[0].base[0]", "expected a knot [t, value]"),
    ("bad reverse flag", lambda d: d["trajectories"][0]["components"][0].update(reverse_on_stance="both"),
     "trajectories[0].components[0].reverse_on_stance", "expected \"left\", \"right\" or null"),
    ("feedback limits", lambda d: d["trajectories"][6]["components"][2]["feedback"].update(v_limits=[0.6, -0.6]),
     "trajectories[6].components[2].feedback.v_limits", "expected low <= high"),
    ("non-positive cycle", lambda d: d["defaults"].update(cycle_duration=0.0), "defaults.cycle_duration",
     "expected a positive number"),
    ("negative step width", lambda d: d["defaults"].update(step_width=-0.1), "defaults.step_width",
     "expected a number >= 0"),
    ("unknown delta", lambda d: d["swing_foot_delta"].update(lateral=[]), "swing_foot_delta.lateral",
     "unknown field"),
    ("non-finite", lambda d: d.update(state_duration="inf"), "state_duration", "expected a number"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_loader_rejects_with_a_precise_message(case):
    _, edit, field, expected = case
    with pytest.raises(ValueError) as err:
        _testing._parse_controller(_edit(edit), "styles/normal_edited.json")
    msg = str(err.value)
    assert msg.startswith(f"styles/normal_edited.json: {field}: "), msg
    assert expected in msg, msg


def test_loader_rejects_invalid_json_and_missing_files(tmp_path):
    # the message names the field the text broke off in
    with pytest.raises(ValueError, match=r"^x\.json: format: not valid JSON"):
        _testing._parse_controller('{"format": ', "x.json")
    missing = tmp_path / "nope.json"
    with pytest.raises(ValueError, match="nope.json: cannot open"):
        _testing._load_controller(str(missing))


def test_binding_checks_joints_against_the_character():
    bipv3 = str(CHARACTERS / "bipv3.json")

    def extra_gain(d):
        d["gains"]["tail"] = dict(d["gains"]["lHip"])

    def missing_gain(d):
        del d["gains"]["rToeJoint"]
        d["trajectories"] = [t for t in d["trajectories"] if not t["joint"].endswith("ToeJoint")]

    with pytest.raises(ValueError, match="gains name joint 'tail', which the character does not have"):
        _testing._bind_controller(bipv3, _edit(extra_gain))
    with pytest.raises(ValueError, match="no gains for joint 'rToeJoint'"):
        _testing._bind_controller(bipv3, _edit(missing_gain))
