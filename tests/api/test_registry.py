"""Engines registered at run time: a C++ plugin and an engine written in Python, behind the same interface."""
import numpy as np
import pytest

import locotest
from locotest.registry import example_plugin_path


@pytest.fixture(autouse=True)
def _unregister_test_engines():
    before = set(locotest.engines())
    yield
    for name in set(locotest.engines()) - before:
        if locotest.engine_info(name)["origin"] == "python":
            locotest.unregister_engine(name)


def walk_hash(engine, seconds=1.0, **options):
    w = locotest.World(engine, threads=1, **options)
    c = w.add_character("instant", controller="normal")
    w.run(seconds)
    return w.state_hash()


@pytest.mark.skipif(example_plugin_path() is None, reason="the example plugin is built only with ODE")
def test_a_plugin_engine_gives_the_bits_of_the_same_adapter_built_in():
    if "ode-plugin" not in locotest.engines():
        assert locotest.load_engine_plugin(example_plugin_path()) == ["ode-plugin"]
    info = locotest.engine_info("ode-plugin")
    assert info["origin"].startswith("plugin ") and info["library"] == locotest.engine_info("ode")["library"]
    assert locotest.engine_options("ode-plugin") == locotest.engine_options("ode")
    assert walk_hash("ode-plugin") == walk_hash("ode")
    with pytest.raises(ValueError, match="already registered"):
        locotest.load_engine_plugin(example_plugin_path())


def test_a_file_that_is_not_a_plugin_is_named(tmp_path):
    with pytest.raises(ValueError, match="cannot load engine plugin '.*nothing.so'"):
        locotest.load_engine_plugin(tmp_path / "nothing.so")
    other = next(p for p in (example_plugin_path().parent.parent).glob("liblocotest_ode_rng*.so")) \
        if example_plugin_path() else None
    if other is not None:
        with pytest.raises(ValueError, match="is not a locotest engine plugin"):
            locotest.load_engine_plugin(other)


class Ballistic(locotest.PythonEngine):
    """Bodies that fly freely under gravity, joints ignored: the smallest engine that runs a World."""

    def __init__(self, options):
        self.g = options["gravity"]
        self.calls = {"torques": 0}
        self.chars = []

    def add_character(self, model, pose):
        self.chars.append(np.array(pose, copy=True))
        return len(self.chars) - 1

    def fix_root(self, character, fixed):
        pass

    def set_bodies(self, character, states):
        self.chars[character][:] = states

    def read_bodies(self, character, out):
        out[:] = self.chars[character]

    def add_joint_torques(self, character, torques):
        self.calls["torques"] += 1
        self.last_torques = np.array(torques)

    def add_body_wrench(self, character, body, force, torque):
        pass

    def step(self, dt):
        for s in self.chars:
            s[:, 8] += self.g * dt
            s[:, 0:3] += s[:, 7:10] * dt

    def contacts(self, character):
        return np.zeros((0, 7))


def register_ballistic(name="ballistic-test", cls=Ballistic):
    if name in locotest.engines():
        locotest.unregister_engine(name)
    locotest.register_engine(name, cls, library="test", solver="explicit Euler", options=[
        {"name": "gravity", "type": "number", "default": -9.8, "min": -100, "max": 100, "doc": "m/s^2 along y"}])
    return name


def test_a_python_engine_runs_a_world():
    name = register_ballistic()
    assert name in locotest.engines()
    info = locotest.engine_info(name)
    assert info["origin"] == "python" and info["concurrent"] is False
    w = locotest.World(name, threads=2)
    assert w.threads == 1  # a Python engine's worlds step on the calling thread
    c = w.add_character("instant")
    y0 = w.body_positions(c)[:, 1].copy()
    w.step(2000)  # 1 s of free fall
    assert np.allclose(w.body_positions(c)[:, 1], y0 - 0.5 * 9.8 * 1.0, atol=0.01)
    assert w.options == {"gravity": -9.8}
    assert locotest.World(name, gravity=-1.0).options == {"gravity": -1.0}
    with pytest.raises(ValueError, match=f"option 'gravity' of engine '{name}' got 1000"):
        locotest.World(name, gravity=1000.0)


def test_python_engines_step_in_step_worlds_beside_built_in_ones():
    name = register_ballistic()
    worlds = [locotest.World(e, threads=1) for e in (name, "ode", name)]
    for w in worlds:
        w.add_character("instant")
    locotest.step_worlds(worlds, 100, threads=2)
    assert [w.steps_taken for w in worlds] == [100, 100, 100]


def test_an_error_inside_a_python_engine_surfaces_as_itself():
    class Broken(Ballistic):
        def step(self, dt):
            raise ZeroDivisionError("the engine's own error")

    name = register_ballistic("broken-test", Broken)
    w = locotest.World(name)
    w.add_character("instant")
    with pytest.raises(ZeroDivisionError, match="the engine's own error"):
        w.step(1)


def test_an_object_lacking_a_method_is_refused_when_the_world_is_made():
    class Partial:
        def __init__(self, options):
            pass

    locotest.register_engine("partial-test", Partial, replace=True) if "partial-test" in locotest.engines() \
        else locotest.register_engine("partial-test", Partial)
    with pytest.raises(ValueError, match="has no method 'add_character'"):
        locotest.World("partial-test")


def test_registration_errors_are_named():
    register_ballistic()
    with pytest.raises(ValueError, match="already registered"):
        locotest.register_engine("ballistic-test", Ballistic)
    with pytest.raises(ValueError, match="built in and cannot be replaced"):
        locotest.register_engine("ode", Ballistic, replace=True)
    with pytest.raises(ValueError, match="non-empty name"):
        locotest.register_engine("", Ballistic)
    with pytest.raises(ValueError, match="type 'float' is not one of"):
        locotest.register_engine("bad-test", Ballistic, options=[{"name": "x", "type": "float", "default": 1.0}])
    with pytest.raises(ValueError, match="got 5; expected a finite number in \\[0, 1\\]"):
        locotest.register_engine("bad-test", Ballistic,
                                 options=[{"name": "x", "type": "number", "default": 5.0, "min": 0, "max": 1}])
    assert "bad-test" not in locotest.engines()
    assert locotest.unregister_engine("ballistic-test") and not locotest.unregister_engine("ode")
