"""locotest.make_character: the editor's construction rules, the reproduction of instant, bad parameters, the
gains of a generated character."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import locotest
from locotest import character_generator as cg


def _figures(a, b, path=""):
    """Every (path, generated, shipped) number of b, walking a alongside; structure and text must match."""
    if isinstance(b, dict):
        assert isinstance(a, dict), path
        extra = set(a) - set(b) - {"generator"}
        assert set(b) <= set(a) and not extra, f"{path}: keys differ: {sorted(set(b) ^ set(a))}"
        for k in b:
            if k not in ("name", "description"):
                yield from _figures(a[k], b[k], f"{path}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), f"{path}: {a!r} against {b!r}"
        for i, (x, y) in enumerate(zip(a, b)):
            yield from _figures(x, y, f"{path}[{i}]")
    elif isinstance(b, (int, float)) and not isinstance(b, bool):
        yield path, a, b
    else:
        assert a == b, f"{path}: {a!r} against {b!r}"


def test_the_defaults_reproduce_the_shipped_instant_in_every_figure():
    shipped = json.loads(Path(locotest.character_path("instant")).read_text())
    figures = list(_figures(locotest.make_character(), shipped))
    assert len(figures) > 400  # masses, inertias, positions, shapes, anchors, axes, limits, softness
    worst = max(figures, key=lambda f: abs(f[1] - f[2]))
    assert abs(worst[1] - worst[2]) < 1e-9, f"{worst[0]}: generated {worst[1]!r}, shipped {worst[2]!r}"
    # written to the shipped file's 12 significant digits, every figure is the shipped one exactly
    assert [f for f in figures if f[1] != f[2]] == []


def test_the_defaults_walk_instants_walk_bit_for_bit(tmp_path):
    path = tmp_path / "default.json"
    locotest.make_character(path)
    assert _hash_after(path) == _hash_after(locotest.character_path("instant"))


def test_the_height_sets_the_head_unit_and_the_mass_goes_with_its_cube():
    base, tall = locotest.make_character(), locotest.make_character(height=1.3 * cg.INSTANT_HEIGHT)
    assert tall["height"] == pytest.approx(1.3 * base["height"], rel=1e-11)
    m0 = sum(b["mass"] for b in base["bodies"])
    m1 = sum(b["mass"] for b in tall["bodies"])
    assert m1 == pytest.approx(1.3 ** 3 * m0, rel=1e-10)
    assert tall["generator"]["reference_mass"] == m0
    assert cg.mass_ratio(tall) == pytest.approx(1.3 ** 3, rel=1e-10)


def test_longer_thighs_at_the_same_height_shorten_the_rest():
    # the thigh is 1.824 head units of the figure's 7.71: 20 % longer at the same height, the head unit
    # shrinks by 7.71 / (7.71 + 0.2 * 1.824)
    d, base = locotest.make_character(thigh=1.2), locotest.make_character()
    joints = {j["name"]: j for j in d["joints"]}
    joints0 = {j["name"]: j for j in base["joints"]}
    assert d["height"] == pytest.approx(base["height"], rel=1e-10)
    shrink = 7.71 / (7.71 + 0.2 * 1.824)
    thigh, thigh0 = 2 * joints["lHip"]["anchor_child"][1], 2 * joints0["lHip"]["anchor_child"][1]
    shin, shin0 = 2 * joints["lKnee"]["anchor_child"][1], 2 * joints0["lKnee"]["anchor_child"][1]
    assert thigh == pytest.approx(1.2 * shrink * thigh0, rel=1e-10)
    assert shin == pytest.approx(shrink * shin0, rel=1e-10)


def test_mass_sets_the_density():
    d = locotest.make_character(mass=80.0)
    assert sum(b["mass"] for b in d["bodies"]) == pytest.approx(80.0, rel=1e-10)
    assert d["generator"]["parameters"]["mass"] == 80.0 and "density" not in d["generator"]["parameters"]


def test_the_limb_inertias_keep_the_editors_floor():
    d = {b["name"]: b for b in locotest.make_character(height=0.7 * cg.INSTANT_HEIGHT)["bodies"]}
    assert d["lUpperArm"]["inertia"] == [0.03, 0.03, 0.03]
    assert d["lUpperLeg"]["inertia"][1] == 0.04


@pytest.mark.parametrize("kwargs,match", [
    (dict(thigh=0.0), r"thigh = 0\.0 is out of range; allowed: 0\.5 to 2"),
    (dict(shin=-1), r"shin = -1 is out of range"),
    (dict(upper_arm=3.0), r"upper_arm = 3\.0 is out of range; allowed: 0\.5 to 2"),
    (dict(density=-900), r"density = -900 is out of range; allowed: 100 to 3000 \(kg/m\^3\)"),
    (dict(mass=0), r"mass = 0 is out of range; allowed: 6 to 165 \(kg\)"),
    (dict(height=10.0), r"height = 10\.0 is out of range; allowed: 1\.2 to 3 \(m\)"),
    (dict(height=0.6), r"height = 0\.6 is out of range; allowed: 1\.2 to 3 \(m\)"),
    (dict(height=float("nan")), r"height = nan is out of range"),
    (dict(foot_width=1.4, hip_width=0.9), r"foot_width = 1\.4 makes the feet wider than the hips are apart.*below 1\.32"),
    (dict(foot_width=1.2, hip_width=0.8), r"foot_width = 1\.2 makes the feet wider.*hip_width = 0\.8.*below 1\.173"),
    (dict(density=900, mass=50), r"give density or mass, not both"),
    (dict(height=1.2, mass=150), r"mass = 150 kg needs a density of .* kg/m\^3 at these proportions; allowed: "
                                 r"\d.* to \d.* kg here \(densities 100 to 3000\)"),
])
def test_out_of_bounds_parameters_name_the_parameter_and_its_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        locotest.make_character(**kwargs)


def test_a_non_number_is_a_type_error():
    with pytest.raises(TypeError, match="thigh must be a number, got str"):
        locotest.make_character(thigh="long")


def test_make_character_writes_a_file_the_world_builds(tmp_path):
    path = tmp_path / "tall.json"
    d = locotest.make_character(path, name="tall", height=2.0, shin=1.1)
    assert json.loads(path.read_text()) == d
    w = locotest.World("ode")
    c = w.add_character(str(path))
    assert w.character_height(c) == pytest.approx(2.0, rel=1e-10)
    assert sum(w.body_masses(c)) == pytest.approx(sum(b["mass"] for b in d["bodies"]), rel=1e-10)


def test_a_malformed_generator_block_is_refused(tmp_path):
    d = locotest.make_character()
    d["generator"]["unexpected"] = 1
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"generator\.unexpected: unknown field"):
        locotest.World("ode").add_character(str(path))


# -- gains ------------------------------------------------------------------------------------------------

def _normal():
    return json.loads(Path(locotest.controller_path("normal")).read_text())


def test_the_editor_rule_scales_kp_and_resets_kd_except_the_root_and_toes():
    ctl = _normal()
    out = cg.scale_gains(ctl, 2.0, "editor")
    for joint, g in out["gains"].items():
        g0 = ctl["gains"][joint]
        if joint == "root" or joint.endswith("ToeJoint"):
            assert g == g0
        else:
            assert g["kp"] == 2.0 * g0["kp"] and g["kd"] == pytest.approx(2 * math.sqrt(2.0 * g0["kp"]))
            assert g["torque_limit"] == g0["torque_limit"]
    assert ctl == _normal()  # the input is left alone


def test_the_proportional_rule_is_the_identity_at_one():
    assert cg.scale_gains(_normal(), 1.0, "proportional") == _normal()
    out = cg.scale_gains(_normal(), 0.5, "proportional")
    assert out["gains"]["lHip"]["kd"] == 0.5 * _normal()["gains"]["lHip"]["kd"]


@pytest.mark.parametrize("factor", [0, -1, float("inf"), True])
def test_a_bad_gain_factor_is_refused(factor):
    with pytest.raises(ValueError, match="gain factor must be a positive finite number"):
        cg.scale_gains(_normal(), factor)
    with pytest.raises(ValueError, match="gain_scale must be 'auto', None or a positive number"):
        locotest.World("ode").add_character("instant", controller="normal", gain_scale=factor)


def test_an_unknown_gain_rule_lists_the_rules():
    with pytest.raises(ValueError, match="unknown gain_rule 'double'; expected one of: editor, proportional"):
        locotest.World("ode").add_character("instant", controller="normal", gain_rule="double")


def _hash_after(path, seconds=0.5, **kw):
    w = locotest.World("ode")
    w.add_character(str(path), controller="normal", **kw)
    w.run(seconds)
    return w.state_hash()


def test_auto_gains_leave_instant_and_the_default_generated_character_as_written(tmp_path):
    path = tmp_path / "default.json"
    locotest.make_character(path)
    same = _hash_after(locotest.character_path("instant"))
    assert cg.mass_ratio(json.loads(path.read_text())) == 1.0
    assert _hash_after(path) == same                      # ratio 1: the style's own gains
    assert _hash_after(path, gain_scale=1.3) != same      # a factor changes the walk
    assert _hash_after(locotest.character_path("instant"), gain_scale=None) == same
    # the editor's rule resets kd even at ratio 1, on a generated character; instant's gains stay as written
    assert _hash_after(path, gain_rule="editor") != same
    assert _hash_after(locotest.character_path("instant"), gain_rule="editor") == same


def test_auto_gains_use_the_mass_ratio_of_a_generated_character(tmp_path):
    path = tmp_path / "heavy.json"
    d = locotest.make_character(path, mass=70.0)
    ratio = cg.mass_ratio(d)
    assert ratio == pytest.approx(70.0 / d["generator"]["reference_mass"])
    assert _hash_after(path) == _hash_after(path, gain_scale=ratio)
    assert _hash_after(path) != _hash_after(path, gain_scale=None)


def test_the_cli_writes_the_same_character(tmp_path):
    out = tmp_path / "cli.json"
    r = subprocess.run([sys.executable, "-m", "locotest.cli", "make-character", str(out), "--height", "1.5",
                        "--thigh", "1.1", "--mass", "45"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text()) == locotest.make_character(name="cli", height=1.5, thigh=1.1, mass=45.0)
    assert "total mass 45.000 kg" in r.stdout


def test_the_cli_names_a_bad_parameter(tmp_path):
    r = subprocess.run([sys.executable, "-m", "locotest.cli", "make-character", str(tmp_path / "x.json"),
                        "--shin", "0"], capture_output=True, text=True)
    # argparse refuses it (exit 2) and names the option and its range
    assert r.returncode == 2 and "--shin" in r.stderr and "[0.5, 2]" in r.stderr, r.stderr


def _range_ends():
    for name, (lo, hi, _) in cg.BOUNDS.items():
        for v in (lo, hi):
            yield name, v


@pytest.mark.parametrize("name, value", list(_range_ends()))
def test_each_range_end_builds_a_character_that_loads_and_stands(name, value, tmp_path):
    """Every end of every advertised range, the other parameters at their defaults, writes a file the World
    loads, whose root starts above the fall height, and which stands through the first second of the normal
    walk on ode (whether it walks on is in docs/character_format.md, with the command that shows it)."""
    path = tmp_path / "c.json"
    locotest.make_character(path, **{name: value})
    w = locotest.World("ode")
    c = w.add_character(str(path), controller="normal")
    assert w.body_positions(c)[w.character_model(c)["root"]][1] > w.fall_height == cg.FALL_HEIGHT
    w.run(1.0)
    assert not w.fallen(c), f"{name} = {value:g}: fell at {w.fall_time(c):.3f} s"


@pytest.mark.parametrize("kwargs, match", [
    # the combination that once wrote a file the loader refused (bodies[12].mass 0.000624)
    (dict(height=0.5, density=100, foot_length=0.5),
     r"height = 0\.5, density = 100, foot_length = 0\.5, foot_width = 1 give body 'lFoot' mass 0\.000\d+ kg, "
     r"below the 0\.001 kg a character file allows \(bodies\[12\]\.mass\); change height or density or foot_length"),
    # a root that starts below the fall height: a character that starts fallen and diverged at once
    (dict(height=0.6), r"height = 0\.6, thigh = 1, shin = 1, trunk = 1 put the root \(pelvis\) 0\.336 m above the "
                       r"ground at the start, not above the fall height 0\.35 m"),
])
def test_a_character_that_cannot_be_built_is_refused_before_anything_is_written(kwargs, match, tmp_path,
                                                                               monkeypatch):
    """Within BOUNDS no combination reaches these checks (the ranges were chosen so); widened, as they once
    were, the build checks the figures themselves and writes nothing."""
    monkeypatch.setitem(cg.BOUNDS, "height", (0.5, 3.0, "m"))
    path = tmp_path / "c.json"
    with pytest.raises(ValueError, match=match):
        locotest.make_character(path, **kwargs)
    assert not path.exists()
