"""Every engine option, checked by its effect: changed from its default, it changes the motion of a short run.

The options come from ``locotest.engine_options(engine)``; an option documented to leave this run unchanged is
listed, with the reason, under ``option_without_effect`` in tolerances.py, and checked to leave it unchanged.
That each option takes the values its declaration allows and refuses the rest is test_declared_options.py.
"""
import functools

import numpy as np
import pytest

import locotest
from options import option_table, other_values
from tolerances import tol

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


@pytest.mark.parametrize("engine,option", _options(), ids=[f"{e}-{o}" for e, o in _options()])
def test_an_option_changes_the_motion(engine, option):
    opt = next(o for o in option_table(engine) if o["name"] == option)
    setting = tol("option_setting", engine).get(option, {})
    base = _run(engine, tuple(sorted(setting.items())))
    tried = []
    for value in [setting[option] * 2] if option in setting else other_values(opt):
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
