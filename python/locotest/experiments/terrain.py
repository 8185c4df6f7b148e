"""Ground that is not flat: the normal walk on slopes up and down and on the editor's staircase, per engine.

For each engine (every registered one unless named), the character starts on flat ground in front of
:func:`locotest.terrain.slope` of each angle (up and down) or :func:`locotest.terrain.staircase`, and walks
with its style unchanged; the staircase is also climbed with a higher requested step height (the
controller's ``step_height``, one of its requestable parameters). Per run: walks or falls and when, where
(along the slope, or the highest step a foot stood on), the distance made along the heading, and the wall
time of the run.

    >>> from locotest.experiments import terrain
    >>> df = terrain.terrain_outcomes(engines=["ode"], slopes=(-5, 5), step_heights=(0.0,), seconds=8.0)

``python -m locotest.experiments.terrain --markdown docs/results.md`` writes the ``terrain`` section of the
results file; ``locotest report`` runs it at its size (quick: :data:`QUICK`).
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .. import SimulationDivergedError, World
from .. import engines as available_engines
from .. import terrain as T
from .runner import Sweep

SLOPES = (-20.0, -15.0, -10.0, -5.0, -2.0, 0.0, 2.0, 5.0, 10.0, 15.0, 20.0)
STEP_HEIGHTS = (0.0, 0.1, 0.2)
SLOPE = dict(distance=1.0, length=10.0)
STAIRS = dict(steps=4, rise=0.1, run=0.3, distance=3.0)
# the quick report's size: four slopes and the flat ground, the staircase twice, 10 s walks
QUICK = dict(slopes=(-10.0, -5.0, 0.0, 5.0, 10.0), step_heights=(0.0, 0.2), seconds=10.0)
# a walk that does not fall but makes less than this share of the flat-ground walk's progress has stalled
STALL = 0.5
FULL = dict(slopes=SLOPES, step_heights=STEP_HEIGHTS, seconds=20.0)


def terrain_config(engine: str, kind: str, params: dict, style: str = "normal", character: str = "instant",
                   seconds: float = 20.0, step_height: float | None = None, dt: float = 0.0005,
                   hz: float = 30.0) -> dict[str, Any]:
    """A terrain walk job: ``kind`` 'slope' or 'staircase' of :mod:`locotest.terrain` with ``params``."""
    if kind not in ("slope", "staircase"):
        raise ValueError(f"kind must be 'slope' or 'staircase', got {kind!r}")
    return dict(engine=engine, kind=kind, params=dict(params), style=style, character=character,
                seconds=float(seconds), step_height=step_height, dt=float(dt), hz=float(hz))


def _piece(cfg: dict) -> T.TerrainPiece:
    return (T.slope if cfg["kind"] == "slope" else T.staircase)(**cfg["params"])


def run_terrain_walk(cfg: dict[str, Any]) -> dict[str, Any]:
    """One walk on terrain; stops at a fall. Returns the outcome (see the module docstring)."""
    import locotest
    if cfg["engine"] not in locotest.engines() and cfg["engine"] in ("ode-plugin", "mujoco-python"):
        register_extra_engines()  # a fresh worker process
    piece = _piece(cfg)
    w = World(engine=cfg["engine"], dt=cfg["dt"], terrain=piece)
    c = w.add_character(cfg["character"], controller=cfg["style"])
    ctl = w.controller(c)
    if cfg["step_height"] is not None:
        ctl.step_height = cfg["step_height"]
    rec = w.record(c, hz=cfg["hz"])
    root = w.root_body(c)
    start = w.body_positions(c)[root].copy()
    diverged, error = False, None
    t0 = time.perf_counter()
    try:
        w.run(cfg["seconds"], stop_on_fall=True)
    except SimulationDivergedError as e:
        diverged, error = True, str(e)
    wall = time.perf_counter() - t0
    heading = math.radians(cfg["params"].get("heading_deg", 0.0))
    fwd = np.array([math.sin(heading), 0.0, math.cos(heading)])
    end = w.body_positions(c)[root]
    arrays = rec.as_dict()
    # the highest ground a foot stood on: terrain under each foot while that foot carries weight
    names = w.body_names(c)
    feet = [names.index(n) for n in ("lFoot", "rFoot")]
    com = arrays["com_world"]
    grf = arrays["grf"]
    stood = 0.0
    for k, b in enumerate(feet):
        loaded = np.flatnonzero(grf[:, k, 1] > 50.0)
        for i in loaded:
            stood = max(stood, w.terrain_height(com[i, b, 0], com[i, b, 2]))
    return dict(config=cfg, fell=w.fallen(c) or diverged, fall_time=w.fall_time(c), diverged=diverged, error=error,
                seconds=w.time, gait_steps=ctl.cycle, progress=float((end - start) @ fwd),
                height_under_root=w.terrain_height(end[0], end[2]), highest_stood=stood, wall_seconds=wall,
                physics_steps=w.steps_taken)


def _where(r: dict) -> str:
    cfg = r["config"]
    p = cfg["params"]
    s = r["progress"]
    if cfg["kind"] == "staircase":
        k = int(round(r["highest_stood"] / p["rise"]))
        return "before the stairs" if k <= 0 else f"step {min(k, p['steps'])} of {p['steps']}"
    d, L = p["distance"], p["length"]
    up = p["angle_deg"] > 0
    if p["angle_deg"] == 0:
        return "flat ground"
    if s < d:
        return f"{d - s:.1f} m before the ramp"
    if s <= d + L:
        return f"{s - d:.1f} m {'up' if up else 'down'} the ramp"
    return f"{s - d - L:.1f} m {'onto the plateau' if up else 'beyond the ramp'}"


def terrain_outcomes(engines: Sequence[str] | None = None, slopes: Sequence[float] = SLOPES,
                     step_heights: Sequence[float] = STEP_HEIGHTS, seconds: float = 20.0, style: str = "normal",
                     character: str = "instant", slope: dict | None = None, stairs: dict | None = None,
                     sweep: Sweep | None = None) -> pd.DataFrame:
    """The normal walk (or ``style``) on each slope and on the staircase, per engine.

    Args:
        engines: engine names (default: every registered engine).
        slopes: ramp angles, degrees; positive climbs (:func:`locotest.terrain.slope`).
        step_heights: the controller's requested step height (m) on the staircase, one run each.
        seconds: the length of each walk (it stops at a fall).
        slope: the other arguments of every slope (default :data:`SLOPE`: the ramp 1 m ahead, 10 m long).
        stairs: the staircase's arguments (default :data:`STAIRS`: four steps of 0.1 m rise and 0.3 m run
            3 m ahead, the editor's scene).

    Returns:
        One row per engine and terrain: ``engine``, ``terrain``, ``angle_deg`` (NaN for the stairs; 0 is the
        flat ground), ``step_height``, ``outcome`` ('walks'; 'falls'; 'stalls': did not fall but made less than
        :data:`STALL` of the flat walk's progress), ``walks`` (did not fall), ``fall_time`` (s), ``where``,
        ``progress`` (m along the heading), ``gait_steps``, ``wall_s``.
    """
    engines = list(engines) if engines is not None else available_engines()
    sl = dict(SLOPE, **(slope or {}))
    st = dict(STAIRS, **(stairs or {}))
    cfgs = []
    for e in engines:
        for a in slopes:
            cfgs.append(terrain_config(e, "slope", dict(sl, angle_deg=float(a)), style, character, seconds))
        for h in step_heights:
            cfgs.append(terrain_config(e, "staircase", st, style, character, seconds, step_height=float(h)))
    results = (sweep if sweep is not None else Sweep()).run(run_terrain_walk, cfgs, "terrain walks")
    flat = {c["engine"]: r["progress"] for c, r in zip(cfgs, results)
            if c["kind"] == "slope" and c["params"]["angle_deg"] == 0.0 and not r["fell"]}
    rows = []
    for cfg, r in zip(cfgs, results):
        p = cfg["params"]
        stairs_row = cfg["kind"] == "staircase"
        name = (f"stairs {p['steps']} x {p['rise']:g} m / {p['run']:g} m" if stairs_row
                else "flat" if p["angle_deg"] == 0 else f"slope {p['angle_deg']:+g} deg")
        ref = flat.get(cfg["engine"])
        outcome = ("falls" if r["fell"] else
                   "stalls" if ref is not None and r["progress"] < STALL * ref else "walks")
        rows.append(dict(engine=cfg["engine"], terrain=name, angle_deg=float("nan") if stairs_row else p["angle_deg"],
                         step_height=cfg["step_height"] if stairs_row else 0.0, outcome=outcome, walks=not r["fell"],
                         fall_time=r["fall_time"] if r["fell"] else float("nan"), where=_where(r),
                         progress=r["progress"], gait_steps=r["gait_steps"], wall_s=r["wall_seconds"]))
    return pd.DataFrame(rows)


def terrain_figure(df: pd.DataFrame):
    """Two panels: distance made along the heading against the slope angle (a cross where it fell), and the
    highest stair step reached per engine and requested step height."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw=dict(width_ratios=[3, 2]))
    slopes = df[df["angle_deg"].notna()]
    for e, g in slopes.groupby("engine", sort=False):
        g = g.sort_values("angle_deg")
        line, = a.plot(g["angle_deg"], g["progress"], "-", alpha=0.6, label=e)
        for outcome, marker in (("falls", "x"), ("walks", "o"), ("stalls", "s")):
            h = g[g["outcome"] == outcome]
            a.plot(h["angle_deg"], h["progress"], marker, color=line.get_color(), mfc="none")
    a.axhline(SLOPE["distance"], color="0.6", lw=0.8, ls=":")
    a.set_xlabel("slope (degrees; > 0 climbs)")
    a.set_ylabel("distance along the heading (m)")
    a.set_title("slopes: o walks, s stalls, x falls")
    a.legend(fontsize=8)
    stairs = df[df["angle_deg"].isna()].copy()
    if len(stairs):
        stairs["step"] = [0 if w.startswith("before") else int(w.split()[1]) for w in stairs["where"]]
        # a few hundredths so a zero shows as a sliver
        stairs["step"] = stairs["step"].astype(float).clip(lower=0.05)
        engines = list(dict.fromkeys(stairs["engine"]))
        heights = sorted(stairs["step_height"].unique())
        width = 0.8 / max(1, len(heights))
        for k, h in enumerate(heights):
            g = stairs[stairs["step_height"] == h].set_index("engine").reindex(engines)
            b.bar(np.arange(len(engines)) + k * width, g["step"], width, label=f"step height +{h:g} m")
        b.set_xticks(np.arange(len(engines)) + 0.4 - width / 2)
        b.set_xticklabels(engines, rotation=30, fontsize=8)
        b.set_ylabel("highest step stood on")
        b.set_title("the staircase")
        b.legend(fontsize=8)
    fig.tight_layout()
    return fig


def markdown(df: pd.DataFrame) -> str:
    """The outcome table as Markdown (one row per engine and terrain)."""
    from ..results import markdown_table

    d = df.drop(columns=["angle_deg", "walks"]).rename(columns={"step_height": "step_height (m)", "progress": "progress (m)",
                                                         "fall_time": "fall_time (s)", "wall_s": "wall (s)"})
    return markdown_table(d, spec=".3g")


def summary(df: pd.DataFrame) -> str:
    """Where the walk stops working, per engine, in sentences computed from the table."""
    lines = []
    for e, g in df.groupby("engine", sort=False):
        s = g[g["angle_deg"].notna() & (g["angle_deg"] != 0)]
        parts = []
        for sign, part in (("up", s[s["angle_deg"] > 0]), ("down", s[s["angle_deg"] < 0])):
            if not len(part):
                continue
            part = part.assign(a=part["angle_deg"].abs()).sort_values("a")
            parts.append(f"{sign} " + ", ".join(f"{a:g} deg {o}" for a, o in zip(part["a"], part["outcome"])))
        flat = g[g["angle_deg"] == 0]
        if len(flat):
            parts.insert(0, f"flat {flat['outcome'].iloc[0]} ({flat['progress'].iloc[0]:.1f} m)")
        st = g[g["angle_deg"].isna()]
        parts += [f"stairs at step height +{h:g} m {o} ({where})"
                  for h, o, where in zip(st["step_height"], st["outcome"], st["where"])]
        lines.append(f"- {e}: " + "; ".join(parts) + ".")
    return "\n".join(lines)


DESCRIPTION = ("instant, normal walk, style unchanged; dt 0.5 ms. Slopes: flat ground to 1 m ahead, then a 10 m "
               "ramp at the angle (up: onto a plateau; down: from a plateau at 0 m to the ground below), 6 m wide. "
               "Stairs: the editor's start-up scene, four steps of 0.1 m rise and 0.3 m run from 3 m ahead, climbed "
               "with the style's swing height and with a higher requested step height (the controller's "
               "`step_height`). A walk stops at a fall: a body other than the feet touching the ground or the "
               "terrain, or the root under 0.35 m above the terrain under it. 'stalls': no fall, but less than half "
               "the progress of the flat walk in the same time. 'where': the root's position along "
               "the slope at the fall or the end; for the stairs, the highest step a loaded foot stood on. "
               "'progress': the root's displacement along the heading. 'wall': the run's wall time on one core.")


def section(df: pd.DataFrame, command: str, seconds: float) -> str:
    """The body of the ``terrain`` results section: what ran, the build stamp, the table, the summary."""
    from .. import build_info
    from ..results import machine, stamp

    total = df["wall_s"].sum()
    return "\n".join([
        "## The normal walk on slopes and stairs", "",
        f"Written by `{command}`. {DESCRIPTION} Walks of {seconds:g} s; {len(df)} runs, "
        f"{total:.0f} s of wall time in all.", "",
        stamp(build_info(), machine()), "",
        markdown(df), "",
        summary(df), "",
        agreement(df), "",
        "The controller's swing-foot heights are world heights (docs/controller.md, swing-ankle target): it plans "
        "every step as if the ground were at y = 0. The original adds 1.5 x the terrain height ahead of the swing "
        "foot to them, which this controller leaves out (0 on flat ground); only the requestable parameters "
        "(speed, step height, step width) adapt it here.", ""])


def agreement(df: pd.DataFrame) -> str:
    """Whether the outcome of each terrain depends on the engine, in a sentence computed from the table."""
    keys = ["terrain", "step_height"]
    same, differ = [], []
    for (name, h), g in df.groupby(keys, sort=False):
        label = name + (f" (step height +{h:g} m)" if name.startswith("stairs") else "")
        outcomes = dict(zip(g["engine"], g["outcome"]))
        if len(set(outcomes.values())) == 1:
            same.append(f"{label}: {next(iter(outcomes.values()))}")
        else:
            differ.append(f"{label}: " + ", ".join(f"{e} {o}" for e, o in outcomes.items()))
    n = df["engine"].nunique()
    text = f"Same outcome on all {n} engines: " + ("; ".join(same) if same else "none") + "."
    if differ:
        text += " The engine decides the outcome on: " + "; ".join(differ) + "."
    return text


def main(argv=None) -> None:
    from ..cli_args import add_cluster_arguments, float_in, int_in, output_file
    p = argparse.ArgumentParser(prog="python -m locotest.experiments.terrain",
                                description="The normal walk on slopes and stairs on every engine.")
    p.add_argument("--engines", default="all", help="comma-separated engine names (default: every registered one)")
    p.add_argument("--with-registered", action="store_true",
                   help="also load the example plugin (ode-plugin) and register mujoco-python")
    p.add_argument("--quick", action="store_true", help="the quick report's size (four slopes and the flat ground, 10 s)")
    p.add_argument("--seconds", type=float_in(0, 86400, low_open=True), default=None)
    p.add_argument("--processes", type=int_in(1, 1024), default=None)
    add_cluster_arguments(p)
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--markdown", nargs="?", const="docs/results.md", default=None, metavar="FILE",
                   help="write the 'terrain' section of this results file (default docs/results.md)")
    p.add_argument("--figure", type=output_file, default=None, metavar="PNG", help="save the figure here")
    a = p.parse_args(argv)
    import locotest
    if a.with_registered:
        register_extra_engines()
    engines = locotest.engines() if a.engines == "all" else [e.strip() for e in a.engines.split(",") if e.strip()]
    size = dict(QUICK if a.quick else FULL)
    if a.seconds is not None:
        size["seconds"] = a.seconds
    sweep = Sweep(cache_dir=None if a.no_cache else "default", processes=a.processes,
                  scheduler=a.scheduler, workers=a.workers)
    df = terrain_outcomes(engines, sweep=sweep, **size)
    print(markdown(df))
    print()
    print(summary(df))
    if a.figure:
        from .. import plotting
        plotting.save(terrain_figure(df), a.figure)
    if a.markdown:
        from ..results import write_section
        cmd = "python -m locotest.experiments.terrain" + (" --with-registered" if a.with_registered else "") + \
              (" --quick" if a.quick else "") + (f" --seconds {a.seconds:g}" if a.seconds is not None else "") + \
              " --markdown"
        write_section("terrain", section(df, cmd, size["seconds"]), a.markdown)
        print(f"results: {a.markdown} (section 'terrain')")


def register_extra_engines() -> list[str]:
    """Loads the example C++ plugin (ode-plugin) and registers mujoco-python, where available; returns the
    names it added. Worker processes of a sweep register them again themselves (see run_terrain_walk)."""
    import locotest
    from ..registry import example_plugin_path

    added = []
    if "ode-plugin" not in locotest.engines() and example_plugin_path() is not None:
        added += locotest.load_engine_plugin(example_plugin_path())
    if "mujoco-python" not in locotest.engines():
        try:
            from ..python_engines.mujoco_python import register_mujoco_python
            added.append(register_mujoco_python())
        except ImportError:
            pass
    return added


if __name__ == "__main__":
    main()
