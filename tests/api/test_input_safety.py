"""Hostile files (issue 15, the input half): every one gets locotest's own ValueError naming the file and the
field, never a crash, a bare UnicodeDecodeError, the JSON library's error or an engine's internal text; and a
file valid for one engine is valid for every engine."""
import copy
import json
import subprocess
import sys
import textwrap

import pytest

import locotest
from locotest.data import character_path, controller_path


def _char():
    return json.loads(open(character_path("bipv3")).read())


def _ctrl():
    return json.loads(open(controller_path("normal")).read())


def _write(tmp_path, data, name="hostile.json"):
    p = tmp_path / name
    if isinstance(data, bytes):
        p.write_bytes(data)
    else:
        p.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(p)


def _load_character(path, engine="ode"):
    return locotest.World(engine).add_character(path)


def _load_controller(path, engine="ode"):
    return locotest.World(engine).add_character("bipv3", controller=path)


def _own_error(fn, path, *fragments):
    """fn(path) raises locotest's ValueError (not a subclass such as UnicodeDecodeError) naming the file and each
    fragment."""
    with pytest.raises(Exception) as e:
        fn(path)
    assert type(e.value) is ValueError, f"{type(e.value).__name__}: {e.value}"
    msg = str(e.value)
    assert msg.startswith(path), msg
    for f in fragments:
        assert f in msg, msg
    return msg


def _in_subprocess(code: str, timeout=120):
    """Runs code in a fresh interpreter (a stack overflow or an abort must not take the test run with it)."""
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                       timeout=timeout)
    assert r.returncode == 0, f"exit {r.returncode}\nstdout: {r.stdout[-2000:]}\nstderr: {r.stderr[-2000:]}"
    return r.stdout


# --- nesting, size -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["character", "controller"])
def test_deeply_nested_vector_is_refused_without_overflowing_the_stack(tmp_path, kind):
    # a vector field holding 100,000 nested arrays: the message used to be built by a recursive dump
    if kind == "character":
        text = json.dumps(_char()).replace('"position": [', '"position": ' + "[" * 100_000 + "]" * 100_000 + ", \"x\": [", 1)
    else:
        text = json.dumps(_ctrl()).replace('"scale": [', '"scale": ' + "[" * 100_000 + "]" * 100_000 + ", \"x\": [", 1)
    path = _write(tmp_path, text)
    out = _in_subprocess(f"""
        import locotest
        try:
            w = locotest.World("ode")
            if {kind!r} == "character":
                w.add_character({path!r})
            else:
                w.add_character("bipv3", controller={path!r})
        except ValueError as e:
            print(type(e).__name__, e)
        """)
    assert out.startswith("ValueError " + path), out
    assert "nested deeper than 32 levels" in out, out


@pytest.mark.parametrize("what,edit,expect", [
    ("bodies", lambda d: d["bodies"].extend(copy.deepcopy(d["bodies"][1]) for _ in range(250)),
     "bodies: expected at most 64 bodies, got 266"),
    ("shapes", lambda d: d["bodies"][0]["shapes"].extend(copy.deepcopy(d["bodies"][0]["shapes"][0]) for _ in range(20)),
     "bodies[0].shapes: expected at most 16 shapes"),
    ("joints", lambda d: d["joints"].append(copy.deepcopy(d["joints"][0])),
     "joints: expected at most 15 joints (one fewer than the bodies), got 16"),
])
def test_character_size_limits(tmp_path, what, edit, expect):
    d = _char()
    edit(d)
    _own_error(_load_character, _write(tmp_path, d), expect)


@pytest.mark.parametrize("what,edit,expect", [
    ("knots", lambda d: d["trajectories"][0]["components"][0].update(base=[[0.5, 0.0]] * 1025),
     "trajectories[0].components[0].base: expected at most 1024 knots, got 1025"),
    ("components", lambda d: d["trajectories"][0]["components"].extend(
        copy.deepcopy(d["trajectories"][0]["components"][0]) for _ in range(8)),
     "trajectories[0].components: expected at most 8 components"),
    ("trajectories", lambda d: d["trajectories"].extend(copy.deepcopy(d["trajectories"][0]) for _ in range(300)),
     "trajectories: expected at most 64 trajectories"),
])
def test_controller_size_limits(tmp_path, what, edit, expect):
    d = _ctrl()
    edit(d)
    _own_error(_load_controller, _write(tmp_path, d), expect)


def test_file_too_large(tmp_path):
    text = json.dumps(_char())
    path = _write(tmp_path, text[:-1] + ', "description": "' + "x" * (17 << 20) + '"}')
    _own_error(_load_character, path, "longer than the 16777216 a data file may hold")


# --- bytes and numbers the JSON library refuses --------------------------------------------------------------------

def test_0xff_in_a_body_name_names_file_and_field(tmp_path):
    text = json.dumps(_char()).encode().replace(b'"name": "lUpperArm"', b'"name": "lUpper\xffArm"', 1)
    msg = _own_error(_load_character, _write(tmp_path, text), "bodies[", ".name: not valid UTF-8 text: byte 0xff")
    assert "line 1, column" in msg


def test_0xff_in_a_controller_joint_name(tmp_path):
    text = json.dumps(_ctrl()).encode().replace(b'"joint": "root"', b'"joint": "ro\xffot"', 1)
    _own_error(_load_controller, _write(tmp_path, text), "trajectories[0].joint: not valid UTF-8 text: byte 0xff")


def test_0xff_in_a_field_name(tmp_path):
    text = json.dumps(_char()).encode().replace(b'"height":', b'"hei\xffght":', 1)
    _own_error(_load_character, _write(tmp_path, text), "(a field name): not valid UTF-8 text")


@pytest.mark.parametrize("token", ["1e999", "-1e999", "1" + "0" * 400])
def test_number_out_of_range_names_file_and_field(tmp_path, token):
    text = json.dumps(_char())
    text = text.replace('"mass": ', '"mass": ' + token + ', "x": ', 1)
    _own_error(_load_character, _write(tmp_path, text), "bodies[0].mass: number out of range",
               "(expected a finite number)")


def test_number_out_of_range_in_a_controller_knot(tmp_path):
    text = json.dumps(_ctrl()).replace('"base": [[', '"base": [[1e999, 0], [', 1)
    _own_error(_load_controller, _write(tmp_path, text), ".base[0][0]: number out of range: 1e999")


def test_message_cut_inside_a_multibyte_character_stays_text(tmp_path):
    # "expected an array of 3 numbers, got <the value, cut at 57 bytes>" used to cut an é in half
    d = _char()
    d["bodies"][0]["position"] = ["a" + "\u00e9" * 60]
    msg = _own_error(_load_character, _write(tmp_path, d), "bodies[0].position: expected an array of 3 numbers")
    assert msg.endswith("...")


@pytest.mark.parametrize("name,expect", [("lUpper\u0000Arm", "without control characters"),
                                         ("l/UpperArm", "without control characters or '/'"),
                                         ("x" * 129, "at most 128 bytes, got 129")])
def test_body_names_every_engine_can_use(tmp_path, engine, name, expect):
    # MuJoCo takes names as C strings: "a\0b" and "a\0c" would both be "a" there
    d = _char()
    d["bodies"][6]["name"] = name
    _own_error(lambda p: _load_character(p, engine), _write(tmp_path, d), "bodies[6].name: expected a name", expect)


def test_field_given_twice(tmp_path):
    text = json.dumps(_char()).replace('"height": ', '"height": 1.0, "height": ', 1)
    _own_error(_load_character, _write(tmp_path, text), "height: field given twice")


# --- every number finite and in a range every engine can take --------------------------------------------------------

CHARACTER_RANGES = [
    ("mass 1e-16", lambda d: d["bodies"][2].update(mass=1e-16), "bodies[2].mass: expected a mass (kg) in [0.001, 100000], got 1e-16"),
    ("mass 1e300", lambda d: d["bodies"][2].update(mass=1e300), "bodies[2].mass: expected a mass (kg)"),
    ("inertia 1e-20", lambda d: d["bodies"][3].update(inertia=[1e-20, 1e-20, 1e-20]),
     "bodies[3].inertia[0]: expected a principal moment (kg m^2) in [1e-08, 100000], got 1e-20"),
    ("radius 1e-300", lambda d: d["bodies"][0]["shapes"][0].update(radius=1e-300), "shapes[0].radius: expected a size (m)"),
    ("box 1e300", lambda d: d["bodies"][12]["shapes"][0].update(size=[0.1, 1e300, 0.1]),
     "bodies[12].shapes[0].size[1]: expected a size (m) in [0.001, 100], got 1e+300"),
    ("position 1e300", lambda d: d["bodies"][1].update(position=[0, 1e300, 0]), "bodies[1].position[1]: expected a coordinate (m)"),
    ("restitution 7", lambda d: d["bodies"][1].update(restitution=7), "bodies[1].restitution: expected a restitution in [0, 1], got 7"),
    ("friction 1e308", lambda d: d["ground"].update(friction=1e308), "ground.friction: expected a friction coefficient"),
    ("cfm 1e6", lambda d: d["bodies"][1].update(contact_cfm=1e6), "bodies[1].contact_cfm: expected a constraint force mixing in [0, 1]"),
    ("erp 5", lambda d: d["ground"].update(contact_erp=5), "ground.contact_erp: expected an error reduction parameter"),
    ("limit 1e300", lambda d: d["joints"][9].update(limits=[-1e300, 0]), "joints[9].limits[0]: expected a joint limit (rad)"),
    ("stop cfm 1e9", lambda d: d["joints"][0].update(limit_cfm=1e9), "joints[0].limit_cfm: expected a constraint force mixing"),
    ("anchor 1e200", lambda d: d["joints"][0].update(anchor_parent=[1e200, 0, 0]), "joints[0].anchor_parent[0]: expected a coordinate"),
    ("height 1e-300", lambda d: d.update(height=1e-300), "height: expected a height (m) in [0.01, 100]"),
    ("start velocity 1e6", lambda d: d["start_state"]["root"].update(velocity=[1e6, 0, 0]),
     "start_state.root.velocity[0]: expected a velocity (m/s) in [-100, 100], got 1000000"),
    ("start spin 1e300", lambda d: d["start_state"]["root"].update(angular_velocity=[0, 1e300, 0]),
     "start_state.root.angular_velocity[1]: expected an angular velocity"),
    ("heading 1e300", lambda d: d["start_state"].update(heading=1e300), "start_state.heading: expected a heading (rad)"),
]


@pytest.mark.parametrize("name", [c[0] for c in CHARACTER_RANGES])
def test_character_numbers_in_range(tmp_path, engine, name):
    _, edit, expect = next(c for c in CHARACTER_RANGES if c[0] == name)
    d = _char()
    edit(d)
    # the same message on every engine: the file is refused before any engine sees it
    _own_error(lambda p: _load_character(p, engine), _write(tmp_path, d), expect)


CONTROLLER_RANGES = [
    ("gain scale 1e308", lambda d: d["gains"]["lKnee"].update(scale=[1e308, 1, 1]),
     "gains.lKnee.scale[0]: expected a scale in [0, 100], got 1e+308"),
    ("kp 1e300", lambda d: d["gains"]["lHip"].update(kp=1e300), "gains.lHip.kp: expected a gain in [0, 1000000]"),
    ("torque limit 1e300", lambda d: d["gains"]["root"].update(torque_limit=1e300), "gains.root.torque_limit: expected a torque limit"),
    ("knot 1e300", lambda d: d["trajectories"][0]["components"][0].update(base=[[0.0, 1e300]]),
     "trajectories[0].components[0].base[0][1]: expected a knot value in [-1000, 1000]"),
    ("cycle 1e-300", lambda d: d["defaults"].update(cycle_duration=1e-300), "defaults.cycle_duration: expected a duration (s) in [0.01, 100]"),
    ("speed 1e300", lambda d: d["defaults"].update(speed=1e300), "defaults.speed: expected a speed (m/s)"),
    ("state duration 1e300", lambda d: d.update(state_duration=1e300), "state_duration: expected a duration (s)"),
    ("hip velocity 1e300", lambda d: d["stance_hip"].update(max_velocity=1e300), "stance_hip.max_velocity: expected an angular velocity"),
]


@pytest.mark.parametrize("name", [c[0] for c in CONTROLLER_RANGES])
def test_controller_numbers_in_range(tmp_path, name):
    _, edit, expect = next(c for c in CONTROLLER_RANGES if c[0] == name)
    d = _ctrl()
    edit(d)
    _own_error(_load_controller, _write(tmp_path, d), expect)


def test_shipped_files_load():
    # the limits leave every shipped character and style as it was
    for c in locotest.characters():
        for s in locotest.styles():
            locotest.World("ode").add_character(c, controller=s)


# --- one validation every engine agrees on ----------------------------------------------------------------------------

def test_hinge_axis_within_tolerance_loads_on_every_engine(tmp_path):
    # 5e-7 off unit length is inside the documented 1e-6: MuJoCo used to refuse it with its internal text
    d = _char()
    hinge = next(j for j in d["joints"] if j["type"] == "hinge")
    hinge["axis"] = [a * (1 + 5e-7) for a in hinge["axis"]]
    path = _write(tmp_path, d)
    for engine in locotest.engines():
        w = locotest.World(engine)
        c = w.add_character(path)
        w.step(20)
        assert w.body_positions(c).shape == (16, 3), engine


def test_hinge_axis_is_stored_normalised(tmp_path):
    d = _char()
    k = next(i for i, j in enumerate(d["joints"]) if j["type"] == "hinge")
    d["joints"][k]["axis"] = [a * (1 + 5e-7) for a in d["joints"][k]["axis"]]
    model = locotest._core.character_model(_write(tmp_path, d))
    axis = model["joints"][k]["axis"]
    assert sum(a * a for a in axis) == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("edit", ["mass", "inertia"])
def test_what_one_engine_rejects_every_engine_rejects_alike(tmp_path, edit):
    d = _char()
    if edit == "mass":
        d["bodies"][5]["mass"] = 1e-16
    else:
        d["bodies"][5]["inertia"] = [1e-20, 1e-20, 1e-20]
    path = _write(tmp_path, d)
    messages = set()
    for engine in locotest.engines():
        with pytest.raises(ValueError) as e:
            _load_character(path, engine)
        messages.add(str(e.value))
    assert len(messages) == 1, messages


def _chain(n):
    g = _char()["ground"]
    bodies = [dict(name=f"b{i}", mass=1.0, inertia=[0.01, 0.01, 0.01], position=[0, 1.0 + 0.1 * i, 0], friction=0.8,
                   restitution=0.35, contact_cfm=1e-5, contact_erp=0.2,
                   shapes=[dict(type="sphere", center=[0, 0, 0], radius=0.04)]) for i in range(n)]
    joints = [dict(name=f"j{i}", type="hinge", parent=f"b{i - 1}", child=f"b{i}", anchor_parent=[0, 0.05, 0],
                   anchor_child=[0, -0.05, 0], axis=[1, 0, 0], limits=[-1, 1]) for i in range(1, n)]
    return dict(format="locotest-character", version=1, name="chain", root="b0", height=1.0, ground=g,
                bodies=bodies, joints=joints)


def test_the_largest_character_loads_and_steps_on_every_engine(tmp_path):
    # 64 bodies, the limit: every engine takes it and steps it (ODE in about 30 ms a step)
    path = _write(tmp_path, _chain(64))
    for engine in locotest.engines():
        w = locotest.World(engine)
        c = w.add_character(path)
        w.step(2)
        assert w.body_positions(c).shape == (64, 3)


def test_one_body_more_is_refused(tmp_path):
    _own_error(_load_character, _write(tmp_path, _chain(65)), "bodies: expected at most 64 bodies, got 65")
