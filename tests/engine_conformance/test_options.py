"""Every engine option, checked by its effect: changed from its default, it changes the motion of a short run.

The options come from ``locotest.engine_options(engine)``; an option documented to leave this run unchanged is
listed, with the reason, under ``option_without_effect`` in tolerances.py, and checked to leave it unchanged.
"""
import functools
import math

import numpy as np
import pytest

import locotest
from options import option_table, other_values
from tolerances import tol

KINDS = ("number", "integer", "flag", "word")
# a walker beside a ragdoll whose drives hold a hinge, a universal joint and two ball joints against their stops
DRIVES = {"lHip": (150, 0, 0), "lKnee": (-60, 0, 0), "rAnkle": (0, 0, 30), "pelvis_lowerback": (0, -100, 0)}
STEPS = 600


@functools.lru_cache(maxsize=None)
def _run(engine, options: tuple) -> int:
    w = locotest.World(engine=engine, threads=1, **dict(options))
    w.add_character("instant", controller="normal")
    b = w.add_character("instant", start="identity", offset=(3, 0.3, 0))
    names = w.joint_names(b)
    torques = np.zeros((len(names), 3))
    for joint, tau in DRIVES.items():
        torques[names.index(joint)] = tau
    w.set_joint_torques(b, torques)
    w.step(STEPS)
    return w.state_hash()


def _options():
    return [(e, o["name"]) for e in locotest.engines() for o in option_table(e)]


def test_the_table_is_the_options_in_force(engine):
    table = option_table(engine)
    assert {o["name"]: o["default"] for o in table} == locotest.World(engine=engine).options
    for o in table:
        assert o["type"] in KINDS, f"{o['name']}: unknown type {o['type']!r}"
        if o["type"] == "word":
            assert o["default"] in o["choices"], f"{o['name']}: default {o['default']!r} not among its choices"
        if o["type"] in ("number", "integer"):
            # the default is a value the option takes (a sentinel such as -1 "the character's own" included)
            assert o.get("min") is None or o["default"] >= o["min"], o["name"]
            assert o.get("max") is None or o["default"] <= o["max"], o["name"]


@pytest.mark.parametrize("engine,option", _options(), ids=[f"{e}-{o}" for e, o in _options()])
def test_an_option_changes_the_motion(engine, option):
    opt = next(o for o in option_table(engine) if o["name"] == option)
    setting = tol("option_setting", engine).get(option, {})
    base = _run(engine, tuple(sorted(setting.items())))
    tried = []
    for value in other_values(opt):
        if option in setting:
            value = setting[option] * 2
        options = tuple(sorted({**setting, option: value}.items()))
        try:
            h = _run(engine, options)
        except (ValueError, locotest.SimulationDivergedError):
            continue  # not a value this engine takes, or not one it can step this run with
        tried.append(value)
        if h != base:
            break
    assert tried, f"{engine}: no value other than the default was accepted for {option}"
    without = tol("option_without_effect", engine)
    if option in without:
        assert h == base, f"{engine}: {option}={tried[-1]!r} changed the motion, yet is listed as without effect"
    else:
        assert h != base, f"{engine}: {option} set to {tried} left the motion bit for bit the same"


def test_the_options_listed_without_effect_exist(engine):
    names = {o["name"] for o in option_table(engine)}
    assert set(tol("option_without_effect", engine)) <= names
    assert set(tol("option_setting", engine)) <= names


def _bad_values(opt):
    """(value, why) pairs the engine must refuse."""
    bad = []
    if opt["type"] in ("number", "integer"):
        bad += [("high", "a word"), (math.nan, "not a number")]
        if opt.get("min") is not None:
            bad.append((opt["min"] - 1, "below the minimum"))
        if opt.get("max") is not None:
            bad.append((opt["max"] + 1, "above the maximum"))
        if opt["type"] == "integer":
            bad.append((opt["default"] + 0.5, "not a whole number"))
    elif opt["type"] == "flag":
        bad += [(1, "not a bool"), ("yes", "a word")]
    else:
        bad += [("no such choice", "not a choice"), (3, "not a word")]
    return bad


# refusals the adapters do not make yet; each entry fails loudly (strict xfail) once the adapter refuses
KNOWN_GAPS = {(e, name): "the ODE adapter takes a NaN for this number" for e in ("ode", "ode-quick") for name in (
    "gravity", "friction", "bounce_velocity", "contact_surface_layer", "contact_max_correcting_vel", "sor_w")}


def _gap(engine, option):
    reason = KNOWN_GAPS.get((engine, option))
    return [pytest.mark.xfail(strict=True, reason=reason)] if reason else []


@pytest.mark.parametrize("engine,option", [pytest.param(e, o, marks=_gap(e, o)) for e, o in _options()],
                         ids=[f"{e}-{o}" for e, o in _options()])
def test_a_bad_option_value_is_refused_with_its_name(engine, option):
    opt = next(o for o in option_table(engine) if o["name"] == option)
    for value, why in _bad_values(opt):
        with pytest.raises(ValueError) as e:
            locotest.World(engine=engine, **{option: value})
        assert f"'{option}'" in str(e.value), f"{option}={value!r} ({why}): {e.value}"
        if opt["type"] == "word" and isinstance(value, str):
            assert all(c in str(e.value) for c in opt["choices"]), str(e.value)
