"""Robustness maps: the largest push a walk survives, by horizontal direction and by onset phase.

For one style on each engine, every cell (direction, onset phase) gets the push magnitude the walk is
known to survive: pushes of ``duration`` seconds on ``body`` (world frame, at its centre of mass), starting
in gait step ``onset_step`` (counted from 0, the controller's ``cycle``) at the first simulation step whose
phase reaches the onset phase; the walk *survives* when it does not fall (nor blow up) within ``window``
seconds of the push's start.

The edge of survival is chaotic (a few newtons can flip a walk), so a cell's figure is defined on the
magnitudes actually tried, not as a threshold that may not exist:

1. magnitudes go up the stated ``grid`` (default 100, 200, ... 1200 N) until the first that fails;
2. ``bisections`` halvings between the last survived grid magnitude and that failure refine it.

``survived`` is then the largest tried magnitude below which *every* tried magnitude survived, and
``first_fail`` the smallest tried magnitude that failed (just above it; NaN when the whole grid survives:
``capped``). A larger push may still be survived in places (the edge is not one line); the measure is a
lower bound that is the same on every run. The unpushed walk of each engine is run too: an engine whose walk
falls by itself gets no map (NaN).

Directions are angles from the walking direction (+z) towards the character's left (+x), counterclockwise
seen from above: 0 pushes forward, 90 to the left, 180 backwards, 270 to the right.
"""
from __future__ import annotations

import functools
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from .. import engines as available_engines
from .jobs import run_walk, walk_config
from .runner import Sweep

DEFAULT_GRID = tuple(float(m) for m in range(100, 1201, 100))


def push_force(direction_deg: float, magnitude: float) -> list[float]:
    """A horizontal world-frame force (x, y, z) of ``magnitude`` N at ``direction_deg`` (see the module)."""
    a = np.radians(direction_deg)
    return [float(magnitude * np.sin(a)), 0.0, float(magnitude * np.cos(a))]


def _walk(job: dict, magnitude: float) -> dict:
    push = dict(body=job["body"], force=push_force(job["direction"], magnitude), duration=job["duration"],
                onset_step=job["onset_step"], onset_phase=job["phase"], window=job["window"])
    # long enough to reach the onset step (steps of at most ~0.7 s) and to see the window through
    seconds = (job["onset_step"] + 1) * 0.8 + job["window"] + 1.0
    return walk_config(job["engine"], job["character"], job["style"], seconds, hz=10.0, push=push)


def push_survives(job: dict) -> bool:
    """One probe: does the walk of ``job`` (a cell with a ``magnitude``) survive its push?"""
    r = run_walk(_walk(job, job["magnitude"]))
    return bool(not r["fell"] and r.get("push_time") is not None)


def unpushed_survives(job: dict) -> bool:
    """Does the walk of the cell's engine and style stand the same time with a push of 0 N?"""
    return push_survives(dict(job, magnitude=0.0))


def search_edge(job: dict, probe: Callable[[dict], bool] = push_survives) -> dict:
    """One cell of the map: up the grid to the first failure, then bisection (see the module).

    Returns ``survived``, ``first_fail`` (N), ``capped`` (every grid magnitude survived) and ``probes``,
    the (magnitude, survived) pairs in the order tried."""
    probes: list[tuple[float, bool]] = []

    def ok(m: float) -> bool:
        passed = bool(probe(dict(job, magnitude=float(m))))
        probes.append((float(m), passed))
        return passed

    lo, hi = 0.0, None
    for m in job["grid"]:
        if ok(m):
            lo = float(m)
        else:
            hi = float(m)
            break
    if hi is None:
        return dict(survived=lo, first_fail=float("nan"), capped=True, probes=probes)
    for _ in range(int(job["bisections"])):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return dict(survived=lo, first_fail=hi, capped=False, probes=probes)


def robustness_map(character: str = "instant", engines: Sequence[str] | None = None, style: str = "normal",
                   directions: int = 16, phases: int = 4, body: str = "torso", duration: float = 0.2,
                   onset_step: int = 6, window: float = 4.0, grid: Sequence[float] = DEFAULT_GRID,
                   bisections: int = 3, sweep: Sweep | None = None,
                   probe: Callable[[dict], bool] | None = None) -> pd.DataFrame:
    """The map: per engine, direction and onset phase, the largest push survived (see the module).

    Args:
        directions: horizontal directions, evenly spaced from 0 (forward).
        phases: onset phases per step, evenly spaced from 0 (the step's start).
        body, duration, onset_step, window: the push (body name, seconds, gait step counted from 0) and the
            time after its start within which a fall counts.
        grid: ascending magnitudes (N) tried first; bisections: halvings after the first failure.
        probe: replaces the walk (a function of a cell with a ``magnitude`` that says whether it survived),
            for testing the measure on a known edge.

    Returns:
        One row per cell: engine, direction_deg, phase, survived_n, first_fail_n, survived_impulse (N s),
        capped, probes (walks run), resolution_n (the bisected bracket's width), walks_unpushed.

    Raises:
        ValueError: for a non-positive count, duration or window, or a grid that is empty, not ascending or
            not positive.
    """
    for name, v in (("directions", directions), ("phases", phases)):
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"robustness_map: {name} must be an integer >= 1, got {v!r}")
    for name, v in (("duration", duration), ("window", window)):
        if not (float(v) > 0):
            raise ValueError(f"robustness_map: {name} must be > 0 s, got {v!r}")
    grid = [float(m) for m in grid]
    if not grid or any(m <= 0 for m in grid) or any(b <= a for a, b in zip(grid, grid[1:])):
        raise ValueError(f"robustness_map: grid must be ascending positive magnitudes (N), got {grid!r}")
    if not isinstance(bisections, (int, np.integer)) or bisections < 0:
        raise ValueError(f"robustness_map: bisections must be an integer >= 0, got {bisections!r}")
    engines = list(engines) if engines is not None else available_engines()
    sweep = sweep if sweep is not None else Sweep()
    base = dict(character=character, style=style, body=body, duration=float(duration), onset_step=int(onset_step),
                window=float(window), grid=grid, bisections=int(bisections))
    cells = [dict(base, engine=e, direction=float(d), phase=float(p))
             for e in engines for d in np.arange(directions) * 360.0 / directions
             for p in np.arange(phases) / phases]
    if probe is None:
        standing = dict(zip(engines, sweep.run(unpushed_survives, [dict(base, engine=e, direction=0.0, phase=0.0)
                                                                   for e in engines], "unpushed walks")))
        fn = search_edge
    else:
        standing = {e: True for e in engines}
        fn = functools.partial(search_edge, probe=probe)
    todo = [c for c in cells if standing[c["engine"]]]
    found = dict(zip(range(len(todo)), sweep.run(fn, todo, "robustness map")))
    rows, k = [], 0
    for c in cells:
        row = dict(engine=c["engine"], direction_deg=c["direction"], phase=c["phase"], walks_unpushed=standing[c["engine"]])
        if standing[c["engine"]]:
            r = found[k]
            k += 1
            row.update(survived_n=r["survived"], first_fail_n=r["first_fail"], capped=r["capped"], probes=len(r["probes"]))
        else:
            row.update(survived_n=float("nan"), first_fail_n=float("nan"), capped=False, probes=0)
        row["survived_impulse"] = row["survived_n"] * duration
        row["resolution_n"] = row["first_fail_n"] - row["survived_n"]
        rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs.update(base, directions=directions, phases=phases)
    return df


def robustness_summary(df: pd.DataFrame) -> pd.DataFrame:
    """One number per engine and its context: the mean survived impulse over every cell (N s), the weakest
    and the strongest cell's, the direction of the weakest, and the cells whose whole grid survived."""
    rows = []
    for e, g in df.groupby("engine", sort=False):
        weakest = g.loc[g["survived_n"].idxmin()] if g["survived_n"].notna().any() else None
        rows.append(dict(engine=e, mean_survived_impulse=g["survived_impulse"].mean(),
                         min_survived_impulse=g["survived_impulse"].min(), max_survived_impulse=g["survived_impulse"].max(),
                         weakest_direction_deg=weakest["direction_deg"] if weakest is not None else float("nan"),
                         weakest_phase=weakest["phase"] if weakest is not None else float("nan"),
                         capped_cells=int(g["capped"].sum()), cells=len(g)))
    return pd.DataFrame(rows).sort_values("mean_survived_impulse", ascending=False, na_position="last") \
        .reset_index(drop=True)


def robustness_table(df: pd.DataFrame) -> pd.DataFrame:
    """The map as a wide table: one row per engine and onset phase, one column per direction, each cell
    "survived / first failing" magnitude (N; "–" for none: the whole grid survived, or no map)."""
    def cell(r):
        s = "–" if not np.isfinite(r["survived_n"]) else f"{r['survived_n']:.0f}"
        f = "–" if not np.isfinite(r["first_fail_n"]) else f"{r['first_fail_n']:.0f}"
        return f"{s} / {f}"
    d = df.assign(cell=df.apply(cell, axis=1))
    t = d.pivot(index=["engine", "phase"], columns="direction_deg", values="cell")
    t = t.reindex(pd.MultiIndex.from_frame(d[["engine", "phase"]].drop_duplicates()))
    t.columns = [f"{c:g}°" for c in t.columns]
    t = t.reset_index()
    # the onset phase is a fraction of the step (0, 0.25, ...): as text, so that a table's number format keeps it
    t["phase"] = [f"{v:g}" for v in t["phase"]]
    return t


def polar_figure(df: pd.DataFrame, title: str | None = None):
    """One polar panel per onset phase, the engines overlaid: the survived magnitude (N) by direction
    (0 = forward, at the top; 90 = the character's left)."""
    from ..plotting import _plt
    plt = _plt()
    phases = sorted(df["phase"].unique())
    fig, axes = plt.subplots(1, len(phases), subplot_kw=dict(projection="polar"), figsize=(4.2 * len(phases), 4.4),
                             squeeze=False, gridspec_kw=dict(wspace=0.45))
    top = np.nanmax(df["survived_n"].to_numpy(dtype=float)) if df["survived_n"].notna().any() else 1.0
    for ax, p in zip(axes[0], phases):
        for i, (e, g) in enumerate(df[df["phase"] == p].groupby("engine", sort=False)):
            g = g.sort_values("direction_deg")
            a = np.radians(np.append(g["direction_deg"].to_numpy(), g["direction_deg"].iloc[0]))
            r = np.append(g["survived_n"].to_numpy(dtype=float), g["survived_n"].iloc[0])
            ax.plot(a, r, marker="o", ms=3, lw=1.3, color=f"C{i}", label=e)
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(1)  # counterclockwise: 90 degrees is the character's left
        ax.set_ylim(0, top * 1.1 if np.isfinite(top) and top > 0 else 1.0)
        # the magnitudes' labels small, on the front-right diagonal (pushes from there fall soonest)
        ax.set_rlabel_position(337.5)
        ax.tick_params(axis="y", labelsize=7)
        ax.tick_params(axis="x", labelsize=8, pad=1)
        ax.set_title(f"onset phase {p:.2f}", fontsize=10, pad=14)
    axes[0][-1].legend(loc="upper left", bbox_to_anchor=(1.2, 1.0), fontsize=8)
    fig.suptitle(title or "largest push survived (N) by direction; 0 = forward, 90 = left", y=1.04)
    return fig
