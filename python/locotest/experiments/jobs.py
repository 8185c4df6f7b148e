"""The runs experiments are made of, as top-level functions of a configuration dict (picklable)."""
from __future__ import annotations

import time
from typing import Any

from .. import SimulationDivergedError, World, analysis

# what a walk keeps of its recording: enough for every analysis, small enough to cache
KEPT = ("time", "cycle", "phase", "stance", "com_root", "com_world", "orientations", "root_position", "heading", "grf",
        "joint_angles")


class StoredRecording(dict):
    """A recording's arrays kept after the run (attribute access like a live Recording)."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e


def walk_config(engine: str = "ode", character: str = "instant", style: str = "normal", seconds: float = 20.0,
                dt: float = 0.0005, hz: float = 30.0, options: dict | None = None, params: dict | None = None,
                push: dict | None = None, stop_on_fall: bool = True) -> dict[str, Any]:
    """A walk job. ``params`` sets controller parameters (speed, step_width, ...) after start-up;
    ``push`` = {body, force, duration, onset_step} pushes at the first simulation step of that step; with
    ``onset_phase`` (0..1) at the first simulation step of that step whose phase reaches it, and with
    ``window`` (s) the walk ends that long after the push began (or at ``seconds``, whichever is first)."""
    return dict(engine=engine, character=character, style=style, seconds=float(seconds), dt=float(dt),
                hz=float(hz), options=dict(options or {}), params=dict(params or {}), push=push,
                stop_on_fall=bool(stop_on_fall))


def run_walk(cfg: dict[str, Any]) -> dict[str, Any]:
    """Runs one walk; returns its outcome and the kept recording arrays.

    Outcome keys: ``fell`` and ``fall_time``, ``diverged`` (and ``error``), ``gait_steps`` (stance phases
    completed), ``physics_steps`` (steps of dt), ``seconds``, ``min_root_height``, ``wall_seconds``.
    """
    w = World(engine=cfg["engine"], dt=cfg["dt"], **cfg["options"])
    c = w.add_character(cfg["character"], controller=cfg["style"])
    ctl = w.controller(c)
    for k, v in cfg["params"].items():
        setattr(ctl, k, v)
    rec = w.record(c, hz=cfg["hz"])
    out: dict[str, Any] = dict(config=cfg, diverged=False, error=None, height=w.character_height(c),
                               body_names=w.body_names(c), joint_names=w.joint_names(c), foot_bodies=w.foot_bodies(c),
                               shapes=w.character_shapes(c))
    t0 = time.perf_counter()
    try:
        push = cfg.get("push")
        end = cfg["seconds"]
        if push:
            while ctl.cycle < push["onset_step"] and w.time < cfg["seconds"] and not w.fallen(c):
                w.step(1)
            phase = push.get("onset_phase", 0.0)
            if phase:
                while (ctl.cycle == push["onset_step"] and ctl.phase < phase and w.time < cfg["seconds"]
                       and not w.fallen(c)):
                    w.step(1)
            out["push_time"] = w.time
            out["push_step"], out["push_phase"] = ctl.cycle, ctl.phase
            w.push(c, push["body"], force=push["force"], duration=push.get("duration", 0.2))
            if push.get("window") is not None:
                end = min(end, w.time + push["window"])
        remaining = end - w.time
        if remaining > 0 and not (cfg["stop_on_fall"] and w.fallen(c)):
            w.run(remaining, stop_on_fall=cfg["stop_on_fall"])
    except SimulationDivergedError as e:
        out["diverged"] = True
        out["error"] = str(e)
    out["wall_seconds"] = time.perf_counter() - t0
    out["fell"] = w.fallen(c) or out["diverged"]
    out["fall_time"] = w.fall_time(c)
    out["gait_steps"] = ctl.cycle
    out["physics_steps"] = w.steps_taken
    out["seconds"] = w.time
    arrays = rec.as_dict()
    out["recording"] = StoredRecording({k: arrays[k] for k in KEPT}, height=out["height"])
    out["min_root_height"] = float(arrays["root_position"][:, 1].min())
    return out


def walk_measures(result: dict[str, Any], first_step: int = analysis.SPEED_STEPS[0],
                  last_step: int = analysis.SPEED_STEPS[1]) -> dict[str, Any]:
    """Mean speed and step duration over gait steps first..last of a walk result (NaN when it has fewer)."""
    rec = result["recording"]
    try:
        speed = analysis.mean_speed(rec, first_step, last_step)
        duration = analysis.mean_step_duration(rec, first_step, last_step)
    except ValueError:
        speed = duration = float("nan")
    return dict(speed=speed, step_duration=duration)


def distance(result: dict[str, Any], reference: dict[str, Any], first_step: int = 5, steps: int = 10,
             hz: float = 30.0, bodies: list[int] | None = None) -> float:
    """The study's motion distance between two walk results (NaN if either lacks the steps)."""
    try:
        return analysis.motion_distance(result["recording"], reference["recording"], first_step=first_step,
                                        steps=steps, hz=hz, bodies=bodies, height=reference["height"])
    except ValueError:
        return float("nan")
