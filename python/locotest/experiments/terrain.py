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
from .jobs import TERRAIN_KINDS, run_walk, walk_config
from .runner import Sweep

SLOPES = (-20.0, -15.0, -10.0, -5.0, -2.0, 0.0, 2.0, 5.0, 10.0, 15.0, 20.0)
STEP_HEIGHTS = (0.0, 0.1, 0.2)
SLOPE = dict(distance=1.0, length=10.0)
# the editor's staircase, 6 m wide as the slopes are, so that a walk's sideways drift (up to about a metre in
# 20 s) does not take it off the side of the landing
STAIRS = dict(steps=4, rise=0.1, run=0.3, distance=3.0, width=6.0)
# staircases of other rises (the editor's otherwise), climbed with the style's swing height
RISES = (0.05, 0.15, 0.2)
# the other terrains, by the name the table gives them: (kind of locotest.terrain, its arguments)
EXTRAS = {
    "rough +-2 cm": ("rough", dict(height=0.02, seed=0, distance=1.0, length=10.0)),
    "single step 0.1 m": ("single_step", dict(rise=0.1, distance=2.0, length=1.5)),
    "stepping stones": ("stepping_stones", dict(count=8, size=0.35, gap=0.1, depth=0.3, distance=2.0)),
}
# the controller's terrain adaptations (World.add_character(terrain_adaptation=...)), a column each
ADAPTATIONS = ("off", "swing", "full")
# the quick report's size: four slopes and the flat ground, the staircase twice and at the other rises, the other
# terrains, every adaptation, 10 s walks
QUICK = dict(slopes=(-10.0, -5.0, 0.0, 5.0, 10.0), step_heights=(0.0, 0.2), rises=RISES, extras=tuple(EXTRAS),
             adaptations=ADAPTATIONS, seconds=10.0)
# a walk that does not fall but makes less than this share of the flat-ground walk's progress has stalled
STALL = 0.5
FULL = dict(slopes=SLOPES, step_heights=STEP_HEIGHTS, rises=RISES, extras=tuple(EXTRAS), adaptations=ADAPTATIONS,
            seconds=20.0)


def terrain_config(engine: str, kind: str, params: dict, style: str = "normal", character: str = "instant",
                   seconds: float = 20.0, step_height: float | None = None, dt: float = 0.0005,
                   hz: float = 30.0, engine_source: dict | None = None,
                   terrain_adaptation: str = "off") -> dict[str, Any]:
    """A terrain walk job: ``kind`` a piece of :mod:`locotest.terrain` ('slope', 'staircase', 'rough',
    'single_step', 'stepping_stones') with ``params``, the controller's ``step_height`` requested when given,
    with a terrain adaptation (a :func:`~locotest.experiments.jobs.walk_config`)."""
    if kind not in TERRAIN_KINDS:
        raise ValueError(f"kind must be one of {', '.join(TERRAIN_KINDS)}, got {kind!r}")
    return walk_config(engine, character, style, seconds, dt=dt, hz=hz,
                       params={} if step_height is None else dict(step_height=step_height),
                       terrain=dict(kind=kind, params=params), engine_source=engine_source,
                       terrain_adaptation=terrain_adaptation)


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
    kind = cfg["terrain"]["kind"]
    if kind == "rough" or kind == "stepping_stones":
        begin = p["distance"]
        end = begin + (p["length"] if kind == "rough" else p["count"] * (p["size"] + p["gap"]) + p["gap"])
        if s < begin:
            return f"{begin - s:.1f} m before it"
        return f"{s - begin:.1f} m in" if s <= end else f"{s - end:.1f} m beyond it"
    if kind == "single_step":
        k = p["distance"] + p["length"]
        if s < p["distance"]:
            return f"{p['distance'] - s:.1f} m before the step"
        return "on the step" if s <= k else f"{s - k:.1f} m beyond the step down"
    if kind == "staircase":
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
                     sweep: Sweep | None = None, engine_sources: dict[str, dict] | None = None,
                     rises: Sequence[float] = (), extras: Sequence[str] = (),
                     adaptations: Sequence[str] = ("off",)) -> pd.DataFrame:
    """The normal walk (or ``style``) on each slope, on the staircase and on the other terrains, per engine and
    terrain adaptation.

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
        rises: more staircases, the editor's with each of these rises (m), at the style's step height.
        extras: the other terrains by name, keys of :data:`EXTRAS` (rough ground, a single step, stepping stones).
        adaptations: the controller's terrain adaptations, one run of everything each (``"off"``, ``"swing"``,
            ``"full"``: ``World.add_character(terrain_adaptation=...)``).

    Returns:
        One row per engine, adaptation and terrain: ``engine``, ``adaptation``, ``terrain``, ``angle_deg`` (NaN
        off the slopes; 0 is the flat ground), ``step_height``, ``outcome`` ('walks'; 'falls'; 'stalls': did not
        fall but made less than :data:`STALL` of the flat walk's progress with the same adaptation), ``walks``
        (did not fall), ``fall_time`` (s), ``where``, ``progress`` (m along the heading), ``gait_steps``,
        ``wall_s``.

    Raises:
        ValueError: an unknown extra terrain or adaptation.
    """
    from ..world import TERRAIN_ADAPTATIONS

    engines = list(engines) if engines is not None else available_engines()
    sl = dict(SLOPE, **(slope or {}))
    st = dict(STAIRS, **(stairs or {}))
    sources = dict(engine_sources or {})
    for name in extras:
        if name not in EXTRAS:
            raise ValueError(f"unknown extra terrain {name!r}; expected one of: {', '.join(EXTRAS)}")
    for a in adaptations:
        if a not in TERRAIN_ADAPTATIONS:
            raise ValueError(f"unknown terrain adaptation {a!r}; expected one of: {', '.join(TERRAIN_ADAPTATIONS)}")
    cfgs, names = [], []
    for e in engines:
        src = sources.get(e)
        for ad in adaptations:
            kw = dict(engine_source=src, terrain_adaptation=ad)
            for a in slopes:
                cfgs.append(terrain_config(e, "slope", dict(sl, angle_deg=float(a)), style, character, seconds, **kw))
                names.append("flat" if float(a) == 0 else f"slope {float(a):+g} deg")
            for h in step_heights:
                cfgs.append(terrain_config(e, "staircase", st, style, character, seconds, step_height=float(h), **kw))
                names.append(f"stairs {st['steps']} x {st['rise']:g} m / {st['run']:g} m")
            for r in rises:
                p = dict(st, rise=float(r))
                cfgs.append(terrain_config(e, "staircase", p, style, character, seconds, step_height=0.0, **kw))
                names.append(f"stairs {p['steps']} x {p['rise']:g} m / {p['run']:g} m")
            for name in extras:
                kind, params = EXTRAS[name]
                cfgs.append(terrain_config(e, kind, dict(params), style, character, seconds, **kw))
                names.append(name)
    walks = (sweep if sweep is not None else Sweep()).run(run_walk, cfgs, "terrain walks")
    results = [walk_outcome(w) for w in walks]

    def adaptation(c):
        return c.get("terrain_adaptation", "off")

    flat = {(c["engine"], adaptation(c)): r["progress"] for c, r in zip(cfgs, results)
            if c["terrain"]["kind"] == "slope" and c["terrain"]["params"]["angle_deg"] == 0.0 and not r["fell"]}
    rows = []
    for cfg, r, name in zip(cfgs, results, names):
        p = cfg["terrain"]["params"]
        is_slope = cfg["terrain"]["kind"] == "slope"
        stairs_row = cfg["terrain"]["kind"] == "staircase"
        ref = flat.get((cfg["engine"], adaptation(cfg)))
        outcome = ("falls" if r["fell"] else
                   "stalls" if ref is not None and r["progress"] < STALL * ref else "walks")
        rows.append(dict(engine=cfg["engine"], adaptation=adaptation(cfg), terrain=name,
                         angle_deg=p["angle_deg"] if is_slope else float("nan"),
                         step_height=cfg["params"]["step_height"] if stairs_row else 0.0, outcome=outcome,
                         walks=not r["fell"], fall_time=r["fall_time"] if r["fell"] else float("nan"), where=_where(r),
                         progress=r["progress"], gait_steps=r["gait_steps"], wall_s=r["wall_seconds"]))
    return pd.DataFrame(rows)


def terrain_figure(df: pd.DataFrame):
    """Two panels: distance made along the heading against the slope angle (a cross where it fell), and the
    highest stair step reached per engine and requested step height on the editor's staircase (of the first
    terrain adaptation in the table; the slopes of every adaptation, one line style each)."""
    import matplotlib.pyplot as plt

    if "adaptation" in df:
        order = list(dict.fromkeys(df["adaptation"]))
        styles = dict(zip(order, ["-", "--", ":", "-."] * 4))
    else:
        df = df.assign(adaptation="off")
        order, styles = ["off"], {"off": "-"}

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw=dict(width_ratios=[3, 2]))
    slopes = df[df["angle_deg"].notna()]
    for (e, ad), g in slopes.groupby(["engine", "adaptation"], sort=False):
        g = g.sort_values("angle_deg")
        line, = a.plot(g["angle_deg"], g["progress"], styles[ad], alpha=0.6,
                       label=e if len(order) == 1 else f"{e}, {ad}")
        for outcome, marker in (("falls", "x"), ("walks", "o"), ("stalls", "s")):
            h = g[g["outcome"] == outcome]
            a.plot(h["angle_deg"], h["progress"], marker, color=line.get_color(), mfc="none")
    a.axhline(SLOPE["distance"], color="0.6", lw=0.8, ls=":")
    a.set_xlabel("slope (degrees; > 0 climbs)")
    a.set_ylabel("distance along the heading (m)")
    a.set_title("slopes: o walks, s stalls, x falls")
    a.legend(fontsize=8)
    editor = f"stairs {STAIRS['steps']} x {STAIRS['rise']:g} m / {STAIRS['run']:g} m"
    stairs = df[(df["terrain"] == editor) & (df["adaptation"] == order[0])].copy()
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


# the terrain limits (terrain_limits): grids tried upwards to the first failure, then bisections
LIMIT_GRIDS = {
    "slope up": (2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 20.0, 25.0, 30.0),
    "slope down": (2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 20.0, 25.0, 30.0),
    "stair rise": (0.05, 0.1, 0.15, 0.2, 0.25, 0.3),
}
LIMIT_UNITS = {"slope up": "deg", "slope down": "deg", "stair rise": "m"}


def limit_config(engine: str, edge: str, value: float, adaptation: str = "off", seconds: float = 20.0,
                 style: str = "normal", character: str = "instant", engine_source: dict | None = None) -> dict:
    """The walk of one probe of :func:`terrain_limits`: a slope of ``value`` degrees up or down (:data:`SLOPE`),
    or the editor's staircase (:data:`STAIRS`) with a rise of ``value`` m."""
    if edge == "stair rise":
        return terrain_config(engine, "staircase", dict(STAIRS, rise=float(value)), style, character, seconds,
                              engine_source=engine_source, terrain_adaptation=adaptation)
    if edge not in ("slope up", "slope down"):
        raise ValueError(f"edge must be one of {', '.join(LIMIT_GRIDS)}, got {edge!r}")
    angle = float(value) if edge == "slope up" else -float(value)
    return terrain_config(engine, "slope", dict(SLOPE, angle_deg=angle), style, character, seconds,
                          engine_source=engine_source, terrain_adaptation=adaptation)


def crossed(result: dict[str, Any]) -> bool:
    """Whether a terrain walk survived and kept going: no fall (nor blow-up) in its time, and its root at least
    half-way along the ramp of a slope (a walk that stalls at its foot, or falls on it, does not count), or a
    loaded foot on the top step of a staircase."""
    r = walk_outcome(result)
    if r["fell"]:
        return False
    cfg = r["config"]["terrain"]
    p = cfg["params"]
    if cfg["kind"] == "staircase":
        return r["highest_stood"] >= p["steps"] * p["rise"] - 1e-9
    return r["progress"] >= p["distance"] + 0.5 * p["length"]


def limit_survives(job: dict) -> bool:
    """One probe of :func:`terrain_limits`: does the walk cross the terrain of ``job['magnitude']``?"""
    cfg = limit_config(job["engine"], job["edge"], job["magnitude"], job["adaptation"], job["seconds"], job["style"],
                       job["character"], job["engine_source"])
    # each walk through the result cache (when the search has one), so that another rule reruns no walk
    walks = Sweep(cache_dir=job.get("cache_dir"), processes=1, progress=False)
    return crossed(walks.run(run_walk, [cfg])[0])


def _search(job: dict) -> dict:
    from .robustness import search_edge

    return search_edge(job, limit_survives)


def terrain_limits(engines: Sequence[str] | None = None, adaptations: Sequence[str] = ADAPTATIONS,
                   edges: Sequence[str] = tuple(LIMIT_GRIDS), seconds: float = 20.0, bisections: int = 2,
                   style: str = "normal", character: str = "instant", sweep: Sweep | None = None,
                   engine_sources: dict[str, dict] | None = None) -> pd.DataFrame:
    """The largest slope up, slope down and stair rise the walk crosses (:func:`crossed`: no fall in
    ``seconds``, half-way along the ramp or onto the top step), per engine and terrain adaptation: up the grid of
    :data:`LIMIT_GRIDS` to the first failure, then ``bisections`` halvings, as the robustness map does
    (:func:`locotest.experiments.robustness.search_edge`; the edge is not one line, so this is the largest
    tried value below which every tried value was crossed).

    Returns:
        One row per engine, adaptation and edge: ``engine``, ``adaptation``, ``edge`` ('slope up', 'slope down',
        'stair rise'), ``unit``, ``survived`` (0 when the first grid value already fails), ``first_fail`` (NaN
        when the whole grid is crossed), ``capped``, ``probes`` (walks run).
    """
    from ..world import TERRAIN_ADAPTATIONS

    engines = list(engines) if engines is not None else available_engines()
    for a in adaptations:
        if a not in TERRAIN_ADAPTATIONS:
            raise ValueError(f"unknown terrain adaptation {a!r}; expected one of: {', '.join(TERRAIN_ADAPTATIONS)}")
    for e in edges:
        if e not in LIMIT_GRIDS:
            raise ValueError(f"unknown edge {e!r}; expected one of: {', '.join(LIMIT_GRIDS)}")
    if isinstance(bisections, bool) or not isinstance(bisections, (int, np.integer)) or bisections < 0:
        raise ValueError(f"bisections must be an integer >= 0, got {bisections!r}")
    sources = dict(engine_sources or {})
    sweep = sweep if sweep is not None else Sweep()
    cache = None if sweep.cache_dir is None else str(sweep.cache_dir)
    jobs = [dict(engine=e, adaptation=a, edge=edge, grid=LIMIT_GRIDS[edge], bisections=int(bisections),
                 seconds=float(seconds), style=style, character=character, engine_source=sources.get(e),
                 cache_dir=cache)
            for e in engines for a in adaptations for edge in edges]
    found = sweep.run(_search, jobs, "terrain limits")
    return pd.DataFrame([dict(engine=j["engine"], adaptation=j["adaptation"], edge=j["edge"],
                              unit=LIMIT_UNITS[j["edge"]], survived=f["survived"], first_fail=f["first_fail"],
                              capped=f["capped"], probes=len(f["probes"])) for j, f in zip(jobs, found)])
