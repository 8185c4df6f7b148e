"""Ground that is not flat: the normal walk on slopes up and down and on the editor's staircase, per engine.

For each engine (every registered one unless named), the character starts on flat ground in front of
:func:`locotest.terrain.slope` of each angle (up and down) or :func:`locotest.terrain.staircase`, and walks
with its style unchanged; the staircase is also climbed with a higher requested step height (the
controller's ``step_height``, one of its requestable parameters). Per run: walks or falls and when, where
(along the slope, or the highest step a foot stood on), the distance made along the heading, and the wall
time of the run.

    >>> from locotest.experiments import terrain
    >>> df = terrain.terrain_outcomes(engines=["ode"], slopes=(-5, 5), step_heights=(0.0,), seconds=8.0)

``locotest terrain --markdown docs/results.md`` writes the ``terrain`` section of the results file (its text:
:mod:`locotest.report.terrain`); ``locotest report`` runs it at its size (quick: :data:`QUICK`).
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .. import engines as available_engines
from .jobs import run_walk, walk_config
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
                   hz: float = 30.0, engine_source: dict | None = None) -> dict[str, Any]:
    """A terrain walk job: ``kind`` 'slope' or 'staircase' of :mod:`locotest.terrain` with ``params``, the
    controller's ``step_height`` requested when given (a :func:`~locotest.experiments.jobs.walk_config`)."""
    if kind not in ("slope", "staircase"):
        raise ValueError(f"kind must be 'slope' or 'staircase', got {kind!r}")
    return walk_config(engine, character, style, seconds, dt=dt, hz=hz,
                       params={} if step_height is None else dict(step_height=step_height),
                       terrain=dict(kind=kind, params=params), engine_source=engine_source)


def walk_outcome(result: dict[str, Any]) -> dict[str, Any]:
    """What the experiment keeps of a terrain walk: the outcome, the distance made along the heading
    (``progress``), the terrain under the root at the end and the highest a loaded foot stood on."""
    cfg = result["config"]
    heading = math.radians(cfg["terrain"]["params"].get("heading_deg", 0.0))
    fwd = np.array([math.sin(heading), 0.0, math.cos(heading)])
    return dict(config=cfg, fell=result["fell"], fall_time=result["fall_time"], diverged=result["diverged"],
                error=result["error"], seconds=result["seconds"], gait_steps=result["gait_steps"],
                progress=float((np.asarray(result["root_end"]) - np.asarray(result["root_start"])) @ fwd),
                height_under_root=result["terrain_under_root"], highest_stood=result["highest_stood"],
                wall_seconds=result["wall_seconds"], physics_steps=result["physics_steps"])


def _where(r: dict) -> str:
    cfg = r["config"]
    p = cfg["terrain"]["params"]
    s = r["progress"]
    if cfg["terrain"]["kind"] == "staircase":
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
                     sweep: Sweep | None = None, engine_sources: dict[str, dict] | None = None) -> pd.DataFrame:
    """The normal walk (or ``style``) on each slope and on the staircase, per engine.

    Args:
        engines: engine names (default: every registered engine).
        slopes: ramp angles, degrees; positive climbs (:func:`locotest.terrain.slope`).
        step_heights: the controller's requested step height (m) on the staircase, one run each.
        seconds: the length of each walk (it stops at a fall).
        slope: the other arguments of every slope (default :data:`SLOPE`: the ramp 1 m ahead, 10 m long).
        stairs: the staircase's arguments (default :data:`STAIRS`: four steps of 0.1 m rise and 0.3 m run
            3 m ahead, the editor's scene).
        engine_sources: per engine that is not built in, where it comes from (see
            :func:`locotest.experiments.jobs.check_engine_source`), so that every worker registers it.

    Returns:
        One row per engine and terrain: ``engine``, ``terrain``, ``angle_deg`` (NaN for the stairs; 0 is the
        flat ground), ``step_height``, ``outcome`` ('walks'; 'falls'; 'stalls': did not fall but made less than
        :data:`STALL` of the flat walk's progress), ``walks`` (did not fall), ``fall_time`` (s), ``where``,
        ``progress`` (m along the heading), ``gait_steps``, ``wall_s``.
    """
    engines = list(engines) if engines is not None else available_engines()
    sl = dict(SLOPE, **(slope or {}))
    st = dict(STAIRS, **(stairs or {}))
    sources = dict(engine_sources or {})
    cfgs = []
    for e in engines:
        src = sources.get(e)
        for a in slopes:
            cfgs.append(terrain_config(e, "slope", dict(sl, angle_deg=float(a)), style, character, seconds,
                                       engine_source=src))
        for h in step_heights:
            cfgs.append(terrain_config(e, "staircase", st, style, character, seconds, step_height=float(h),
                                       engine_source=src))
    walks = (sweep if sweep is not None else Sweep()).run(run_walk, cfgs, "terrain walks")
    results = [walk_outcome(w) for w in walks]
    flat = {c["engine"]: r["progress"] for c, r in zip(cfgs, results)
            if c["terrain"]["kind"] == "slope" and c["terrain"]["params"]["angle_deg"] == 0.0 and not r["fell"]}
    rows = []
    for cfg, r in zip(cfgs, results):
        p = cfg["terrain"]["params"]
        stairs_row = cfg["terrain"]["kind"] == "staircase"
        name = (f"stairs {p['steps']} x {p['rise']:g} m / {p['run']:g} m" if stairs_row
                else "flat" if p["angle_deg"] == 0 else f"slope {p['angle_deg']:+g} deg")
        ref = flat.get(cfg["engine"])
        outcome = ("falls" if r["fell"] else
                   "stalls" if ref is not None and r["progress"] < STALL * ref else "walks")
        rows.append(dict(engine=cfg["engine"], terrain=name, angle_deg=float("nan") if stairs_row else p["angle_deg"],
                         step_height=cfg["params"]["step_height"] if stairs_row else 0.0, outcome=outcome, walks=not r["fell"],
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
