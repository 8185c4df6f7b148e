"""The runs experiments are made of, as top-level functions of a configuration dict (picklable)."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import SimulationDivergedError, World, analysis
from .. import engines as available_engines
from .. import terrain as T
from ..character_generator import make_character
from ..world import TERRAIN_ADAPTATIONS

# the terrain pieces a walk job builds (functions of locotest.terrain)
TERRAIN_KINDS = ("slope", "staircase", "rough", "single_step", "stepping_stones")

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


def walk_config(engine: str = "ode", character: str | dict = "instant", style: str = "normal", seconds: float = 20.0,
                dt: float = 0.0005, hz: float = 30.0, options: dict | None = None, params: dict | None = None,
                push: dict | None = None, stop_on_fall: bool = True, terrain: dict | None = None,
                gain_scale: float | str | None = "auto", gain_rule: str | None = None,
                engine_source: dict | None = None, terrain_adaptation: str = "off",
                pd: str = "explicit") -> dict[str, Any]:
    """A walk job (a plain, picklable dict; its whole content keys the result cache).

    ``character`` is a built-in name or a character file, or a dict of :func:`locotest.make_character`'s
    parameters (the character is built for the walk). ``terrain`` = {kind, params} builds that piece of
    :mod:`locotest.terrain` under the walk (kind: one of :data:`TERRAIN_KINDS`). ``gain_scale``, ``gain_rule``
    and ``terrain_adaptation`` go to ``World.add_character`` (None: its default rule; the adaptation is kept
    in the job only when it is not "off", so the jobs made before it existed keep their cache keys). ``engine_source`` says where an engine that is not
    built in comes from (:func:`check_engine_source`). ``params`` sets controller parameters (speed,
    step_width, step_height, ...) after start-up; ``push`` = {body, force, duration, onset_step} pushes at
    the first simulation step of that step; with ``onset_phase`` (0..1) at the first simulation step of that
    step whose phase reaches it, and with ``window`` (s) the walk ends that long after the push began (or at
    ``seconds``, whichever is first). ``pd`` is the controller's PD mode (``World.add_character``); the
    original's ``"explicit"`` adds no key, so the jobs and the cache entries from before the modes stand."""
    from ..world import PD_MODES
    if pd not in PD_MODES:
        raise ValueError(f"walk_config: unknown pd mode {pd!r}; expected one of: {', '.join(PD_MODES)}")
    if terrain is not None and terrain.get("kind") not in TERRAIN_KINDS:
        raise ValueError(f"walk_config: terrain kind must be one of {', '.join(TERRAIN_KINDS)}, "
                         f"got {terrain.get('kind')!r}")
    if terrain_adaptation not in TERRAIN_ADAPTATIONS:
        raise ValueError(f"walk_config: unknown terrain_adaptation {terrain_adaptation!r}; expected one of: "
                         f"{', '.join(TERRAIN_ADAPTATIONS)}")
    extra = {} if terrain_adaptation == "off" else dict(terrain_adaptation=terrain_adaptation)
    return dict(**extra, engine=engine, character=dict(character) if isinstance(character, dict) else character, style=style,
                seconds=float(seconds), dt=float(dt), hz=float(hz), options=dict(options or {}),
                params=dict(params or {}), push=push, stop_on_fall=bool(stop_on_fall),
                terrain=None if terrain is None else dict(kind=terrain["kind"], params=dict(terrain["params"])),
                gain_scale=gain_scale, gain_rule=gain_rule,
                engine_source=None if engine_source is None else check_engine_source(engine_source),
                **({} if pd == "explicit" else {"pd": pd}))


def check_engine_source(source: dict) -> dict:
    """A walk job's ``engine_source``: where its engine comes from when it is not built in, so that a fresh
    worker process registers it before the walk: ``{"plugin": PATH}`` (a C++ engine plugin) or
    ``{"python": PATH, "register": FUNCTION}`` (a Python file whose ``FUNCTION(name)`` registers the engine),
    and any other keys (a file's hash, say) that only key the result cache."""
    if not isinstance(source, dict) or ("plugin" in source) == ("python" in source):
        raise ValueError(f"engine_source must be a dict with 'plugin' or 'python' (a path), got {source!r}")
    if "python" in source and not isinstance(source.get("register"), str):
        raise ValueError(f"engine_source: a Python file needs 'register', the name of its function, got {source!r}")
    return dict(source)


def load_engine_source(name: str, source: dict) -> None:
    """Registers engine ``name`` from its source (see :func:`check_engine_source`) unless it is registered.

    Raises:
        ValueError: for a bad source, or a plugin that does not register ``name``.
        ImportError: when the Python file cannot be imported (its engine's package is missing, say).
    """
    from .. import load_engine_plugin

    source = check_engine_source(source)
    if name in available_engines():
        return
    if "plugin" in source:
        added = load_engine_plugin(source["plugin"])
        if name not in added:
            raise ValueError(f"engine plugin {source['plugin']} registers {', '.join(added) or 'nothing'}, not {name!r}")
        return
    import importlib.util

    path = Path(source["python"])
    if not path.is_file():
        raise ValueError(f"engine_source: no Python file {str(path)!r} for engine {name!r}")
    spec = importlib.util.spec_from_file_location(f"locotest_engine_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    register = getattr(module, source["register"], None)
    if register is None:
        raise ValueError(f"engine_source: {path} has no function {source['register']!r}")
    register(name)


def terrain_piece(terrain: dict) -> T.TerrainPiece:
    """The :mod:`locotest.terrain` piece of a walk job's ``terrain`` entry."""
    return getattr(T, terrain["kind"])(**terrain["params"])


def _highest_stood(w: World, c: int, arrays: dict) -> float:
    # the highest ground a foot stood on: terrain under each foot while that foot carries weight
    names = w.body_names(c)
    feet = [names.index(n) for n in ("lFoot", "rFoot")]
    com = arrays["com_world"]
    grf = arrays["grf"]
    stood = 0.0
    for k, b in enumerate(feet):
        for i in np.flatnonzero(grf[:, k, 1] > 50.0):
            stood = max(stood, w.terrain_height(com[i, b, 0], com[i, b, 2]))
    return stood


def _point(p) -> tuple[float, float, float]:
    # a position as plain floats, so that two results compare with ==
    return tuple(float(v) for v in p)


def run_walk(cfg: dict[str, Any]) -> dict[str, Any]:
    """Runs one walk (a :func:`walk_config`); returns its outcome and the kept recording arrays.

    Outcome keys: ``fell`` and ``fall_time``, ``diverged`` (and ``error``), ``gait_steps`` (stance phases
    completed), ``physics_steps`` (steps of dt), ``seconds``, ``min_root_height``, ``wall_seconds`` (of the
    stepping), ``root_start`` and ``root_end`` (the root's world position before and after), ``terrain`` (the
    ground walked on, ``Terrain.to_dict``; None for flat ground: the pictures draw it). A generated
    character adds ``generated`` = {height, mass} (its file's); a walk on terrain adds ``terrain_under_root``
    (the terrain's height under the root at the end) and ``highest_stood`` (the highest terrain a loaded foot
    stood on).
    """
    if cfg.get("engine_source") is not None:
        load_engine_source(cfg["engine"], cfg["engine_source"])  # in a fresh worker process, say
    terrain = cfg.get("terrain")
    kw = dict(terrain=terrain_piece(terrain)) if terrain else {}
    add = dict(controller=cfg["style"], gain_scale=cfg.get("gain_scale", "auto"),
               terrain_adaptation=cfg.get("terrain_adaptation", "off"))
    if cfg.get("gain_rule") is not None:
        add["gain_rule"] = cfg["gain_rule"]
    if cfg.get("pd") is not None:
        add["pd"] = cfg["pd"]
    generated = None
    if isinstance(cfg["character"], dict):
        with tempfile.TemporaryDirectory(prefix="locotest-walk-") as tmp:
            path = Path(tmp) / "character.json"
            spec = make_character(path, name="proportions", **cfg["character"])
            generated = dict(height=float(spec["height"]), mass=float(sum(b["mass"] for b in spec["bodies"])))
            w = World(engine=cfg["engine"], dt=cfg["dt"], **kw, **cfg["options"])
            c = w.add_character(str(path), **add)
    else:
        w = World(engine=cfg["engine"], dt=cfg["dt"], **kw, **cfg["options"])
        c = w.add_character(cfg["character"], **add)
    ctl = w.controller(c)
    for k, v in cfg["params"].items():
        setattr(ctl, k, v)
    rec = w.record(c, hz=cfg["hz"])
    root = w.root_body(c)
    out: dict[str, Any] = dict(config=cfg, diverged=False, error=None, height=w.character_height(c),
                               body_names=w.body_names(c), joint_names=w.joint_names(c), foot_bodies=w.foot_bodies(c),
                               shapes=w.character_shapes(c), root_start=_point(w.body_positions(c)[root]))
    if generated is not None:
        out["generated"] = generated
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
    out["root_end"] = _point(w.body_positions(c)[root])
    arrays = rec.as_dict()
    out["recording"] = StoredRecording({k: arrays[k] for k in KEPT}, height=out["height"])
    out["min_root_height"] = float(arrays["root_position"][:, 1].min())
    # the ground the walk was on, for its pictures (Terrain.to_dict; None: flat ground)
    out["terrain"] = w.terrain.to_dict() if terrain else None
    if terrain:
        end_root = out["root_end"]
        out["terrain_under_root"] = w.terrain_height(end_root[0], end_root[2])
        out["highest_stood"] = _highest_stood(w, c, arrays)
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
