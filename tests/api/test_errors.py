"""Bad input gets a clear Python exception naming the problem, never a crash."""
import json
import math

import pytest

import locotest
from locotest.data import character_path


def test_unknown_engine_lists_available():
    with pytest.raises(ValueError) as e:
        locotest.World(engine="vortex")
    msg = str(e.value)
    assert "unknown engine 'vortex'" in msg
    for name in locotest.engines():
        assert name in msg


@pytest.mark.parametrize("dt", [0.0, -0.001, math.nan, math.inf])
def test_bad_dt(dt):
    with pytest.raises(ValueError, match="dt"):
        locotest.World(engine="ode", dt=dt)


@pytest.mark.parametrize("dt,shown", [(-1e-7, "got -1e-07"), (0.25, "got 0.25"), (-0.0, "got -0")])
def test_a_bad_dt_is_named_as_given(dt, shown):
    # the value as it reads back, not to six fixed decimals ("-0.000000" for -1e-7)
    with pytest.raises(ValueError) as e:
        locotest.World(engine="ode", dt=dt)
    assert shown in str(e.value) and "0.000000" not in str(e.value), str(e.value)


def test_threads_out_of_range_get_the_cores_one_message():
    for bad in (-1, 257):
        with pytest.raises(ValueError, match=r"threads must be in \[0, 256\] \(0 = every core\), got " + str(bad)):
            locotest.World(engine="ode", threads=bad)


def test_dt_of_wrong_type():
    with pytest.raises(TypeError, match="dt"):
        locotest.World(engine="ode", dt="0.001")


def test_unknown_option_lists_accepted(engine):
    with pytest.raises(ValueError) as e:
        locotest.World(engine=engine, solver_iterationz=3)
    assert f"unknown option 'solver_iterationz' for engine '{engine}'" in str(e.value)
    # the message lists what the engine accepts
    for name in locotest.World(engine=engine).options:
        assert name in str(e.value)


def test_ill_typed_option():
    with pytest.raises(ValueError, match=r"option 'erp' of engine 'ode' got 'high'; expected a finite number in \(0, 1\]"):
        locotest.World(engine="ode", erp="high")


@pytest.mark.parametrize("ode", [e for e in ("ode", "ode-quick") if e in locotest.engines()])
def test_ode_options_report_the_originals_world(ode):
    o = locotest.World(engine=ode).options
    assert o["erp"] == 0.2 and o["cfm"] == 1e-10 and o["gravity"] == -9.8
    assert o["contact_surface_layer"] == 0.001 and o["max_contacts_per_pair"] == 4
    if ode == "ode-quick":
        assert o["iterations"] == 20 and o["sor_w"] == 1.3


def test_options_in_force_round_trip(engine):
    # every option reported, defaults included, is accepted back as it was reported
    o = locotest.World(engine=engine).options
    assert o
    assert locotest.World(engine=engine, **o).options == o


def test_unknown_character():
    w = locotest.World()
    with pytest.raises(ValueError) as e:
        w.add_character("robot")
    assert "unknown character 'robot'" in str(e.value) and "bipv3" in str(e.value)


def test_missing_character_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        locotest.World().add_character(str(tmp_path / "nothing.json"))


def test_negative_step_count():
    w = locotest.World()
    w.add_character("instant")
    with pytest.raises(ValueError, match="step count must be >= 0"):
        w.step(-1)
    with pytest.raises(TypeError):
        w.step(2.5)


def _write(tmp_path, data):
    p = tmp_path / "broken.json"
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(p)


def _good():
    return json.loads(open(character_path("bipv3")).read())


def _defect(fn):
    d = _good()
    fn(d)
    return d


DEFECTS = {
    "not json": ("{ bodies: [", r"not valid JSON"),
    "unknown joint type": (_defect(lambda d: d["joints"][5].update(type="slider")),
                           r"joints\[5\]\.type: unknown joint type 'slider'"),
    "dangling body": (_defect(lambda d: d["joints"][3].update(child="lUpperArmm")),
                      r"joints\[3\]\.child: names no body: 'lUpperArmm'"),
    "non-positive mass": (_defect(lambda d: d["bodies"][2].update(mass=0.0)),
                          r"bodies\[2\]\.mass: expected a positive number"),
    "bad inertia": (_defect(lambda d: d["bodies"][4].update(inertia=[0.001, 0.001, 0.02])),
                    r"bodies\[4\]\.inertia: principal moments violate the triangle inequality"),
    "negative inertia": (_defect(lambda d: d["bodies"][4].update(inertia=[0.01, -0.02, 0.02])),
                         r"bodies\[4\]\.inertia: expected three positive principal moments"),
    "duplicate body": (_defect(lambda d: d["bodies"][6].update(name="lUpperArm")),
                       r"bodies\[6\]\.name: duplicate body name 'lUpperArm'"),
    "duplicate joint": (_defect(lambda d: d["joints"][6].update(name="lElbow")),
                        r"joints\[6\]\.name: duplicate joint name 'lElbow'"),
    "bad shape size": (_defect(lambda d: d["bodies"][12]["shapes"][0].update(size=[0.1, -0.05, 0.15])),
                       r"bodies\[12\]\.shapes\[0\]\.size: expected three positive box lengths"),
    "bad radius": (_defect(lambda d: d["bodies"][0]["shapes"][0].update(radius=0)),
                   r"bodies\[0\]\.shapes\[0\]\.radius: expected a positive number"),
    "missing field": (_defect(lambda d: d["bodies"][1].pop("mass")), r"bodies\[1\]\.mass: missing required field"),
    "typo field": (_defect(lambda d: d["bodies"][1].update(frction=0.8)), r"bodies\[1\]\.frction: unknown field"),
    "reversed limits": (_defect(lambda d: d["joints"][9].update(limits=[2.5, 0.0])),
                        r"joints\[9\]\.limits: expected low <= high"),
    "non-unit axis": (_defect(lambda d: d["joints"][9].update(axis=[2, 0, 0])),
                      r"joints\[9\]\.axis: expected a unit vector"),
    "wrong format": (_defect(lambda d: d.update(format="urdf")), r"format: expected \"locotest-character\""),
}


@pytest.mark.parametrize("defect", sorted(DEFECTS))
def test_malformed_character_file(tmp_path, defect):
    data, pattern = DEFECTS[defect]
    path = _write(tmp_path, data)
    with pytest.raises(ValueError, match=pattern) as e:
        locotest.World().add_character(path)
    assert "broken.json" in str(e.value)


def test_character_summary_of_shipped_files():
    for name, mass, height in [("bipv3", 70.4, 1.728), ("instant", 50.3982265762, 1.762506)]:
        s = locotest._core.character_summary(character_path(name))
        assert s["total_mass"] == pytest.approx(mass, abs=1e-9)
        assert s["height"] == height
        assert len(s["bodies"]) == 16 and len(s["joints"]) == 15
