"""Does the controller generalise across proportions? The styles on generated characters, on every engine.

Coros et al. (2010) claim their controller works for characters of other proportions unchanged, the gains
rescaled by the mass ratio (as the original editor does when it rebuilds its character). This experiment
walks styles on characters from :func:`locotest.make_character` over a grid of heights (0.7 to 1.3 times
instant's) and leg lengths (thigh and shin together, at the same height), on each engine::

    from locotest.experiments import proportions
    df = proportions.proportions(engines=["ode", "bullet"], seconds=20.0)
    print(proportions.walk_map(df))          # height x leg ratio: walks, or when it fell, per engine
    print(edge_note(df))    # locotest.report.proportions: where generalisation breaks, per engine or not

Every walk goes through the experiments' sweep runner (processes, progress bar, the result cache). The
command line (``locotest proportions``) writes the ``proportions`` section of docs/results.md with
``--markdown``; its text is :mod:`locotest.report.proportions`'.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .. import engines as available_engines
from ..character_generator import INSTANT_HEIGHT
from .jobs import run_walk, walk_config, walk_measures
from .runner import Sweep

HEIGHTS = (0.7, 0.75, 0.8, 0.85, 1.0, 1.15, 1.3)   # x instant's height, denser where the normal walk stops
LEGS = (0.85, 1.0, 1.15)               # x instant's thigh and shin, at the same height
QUICK_HEIGHTS, QUICK_LEGS = (0.7, 1.3), (0.85, 1.15)
SLOW = 0.25   # a walk under this fraction of the best one's speed (same style) hardly advances


def character_grid(heights: Sequence[float] = HEIGHTS, legs: Sequence[float] = LEGS) -> list[dict[str, float]]:
    """The characters of the grid: ``height_factor``, ``leg`` and the ``make_character`` parameters."""
    return [dict(height_factor=float(f), leg=float(leg),
                 params=dict(height=float(f) * INSTANT_HEIGHT, thigh=float(leg), shin=float(leg)))
            for f in heights for leg in legs]


def quick_grid() -> list[dict[str, float]]:
    """The quick report's characters: the height extremes at instant's legs, the leg extremes at its height
    (instant itself, 1x and 1x, is the rest of the report's subject)."""
    return character_grid(QUICK_HEIGHTS, (1.0,)) + character_grid((1.0,), QUICK_LEGS)


def walk_job(engine: str, style: str, character: dict, seconds: float, dt: float = 0.0005,
             gain_scale: float | str | None = "auto", gain_rule: str = "proportional") -> dict[str, Any]:
    """One walk of the experiment: the grid's character built by ``make_character``, walked until it falls or
    the time is up (a :func:`~locotest.experiments.jobs.walk_config`)."""
    return walk_config(engine, dict(character["params"]), style, seconds, dt=dt, gain_scale=gain_scale,
                       gain_rule=gain_rule)


def walk_row(result: dict[str, Any], first_step: int, last_step: int) -> dict[str, Any]:
    """What the experiment keeps of a walk: the outcome (``fell``, ``fall_time``, ``diverged``,
    ``gait_steps``), the mean ``speed`` and ``step_duration`` over gait steps first_step..last_step (NaN when
    fewer were taken, or it fell), the character's ``height`` and ``mass``, and ``wall_seconds`` of the walk."""
    m = walk_measures(result, first_step, last_step)
    fell = bool(result["fell"])
    return dict(fell=fell, fall_time=result["fall_time"], diverged=result["diverged"],
                gait_steps=int(result["gait_steps"]), speed=float(m["speed"]) if not fell else float("nan"),
                step_duration=float(m["step_duration"]) if not fell else float("nan"),
                height=result["generated"]["height"], mass=result["generated"]["mass"],
                simulated=float(result["seconds"]), wall_seconds=result["wall_seconds"])


def proportions(engines: Sequence[str] | None = None, styles: Sequence[str] = ("normal",),
                grid: Sequence[dict] | None = None, seconds: float = 20.0, gain_scale: float | str | None = "auto",
                gain_rule: str = "proportional", first_step: int = 5, last_step: int = 25,
                sweep: Sweep | None = None) -> pd.DataFrame:
    """Walks every style on every character of the grid (default :func:`character_grid`) on every engine.

    Args:
        engines: engine names (default every engine registered).
        styles: walking styles, unchanged but for the gains (``gain_scale``, ``gain_rule``: see
            ``World.add_character``).
        grid: characters as :func:`character_grid` gives them.
        seconds: length of each walk; a walk that lasts it without falling *walks*.
        first_step, last_step: the gait steps the mean speed and step duration are taken over.
        sweep: the runner (default: every core, the result cache).

    Returns:
        One row per engine, style and character: ``engine``, ``style``, ``height_factor``, ``leg``, ``height``
        (m), ``mass`` (kg), ``walks``, ``fall_time`` (s or NaN), ``diverged``, ``gait_steps``, ``speed`` (m/s),
        ``step_duration`` (s), ``wall_seconds``.
    """
    engines = list(engines) if engines is not None else available_engines()
    grid = list(grid) if grid is not None else character_grid()
    cells = [(e, s, ch) for e in engines for s in styles for ch in grid]
    jobs = [walk_job(e, s, ch, seconds, gain_scale=gain_scale, gain_rule=gain_rule) for e, s, ch in cells]
    walks = (sweep if sweep is not None else Sweep()).run(run_walk, jobs, "proportions")
    rows = []
    for (e, s, ch), w in zip(cells, walks):
        r = walk_row(w, first_step, last_step)
        rows.append(dict(engine=e, style=s, height_factor=ch["height_factor"], leg=ch["leg"],
                         height=r["height"], mass=r["mass"], walks=not r["fell"],
                         fall_time=r["fall_time"] if r["fall_time"] is not None else float("nan"),
                         diverged=r["diverged"], gait_steps=r["gait_steps"], speed=r["speed"],
                         step_duration=r["step_duration"], wall_seconds=r["wall_seconds"]))
    return pd.DataFrame(rows)


def _cell(row) -> str:
    if row["walks"]:
        return f"{row['speed']:.2f} m/s, {row['step_duration']:.3f} s" if math.isfinite(row["speed"]) else "walks"
    what = "diverges" if row["diverged"] else "falls"
    return f"{what} at {row['fall_time']:.1f} s" if math.isfinite(row["fall_time"]) else what


def walk_map(df: pd.DataFrame, style: str | None = None) -> pd.DataFrame:
    """Per engine (columns) and character (rows: height factor, leg ratio): the mean speed and step duration
    of a walk, or when it fell. ``style``: one of the styles in ``df`` (default the first)."""
    style = style if style is not None else df["style"].iloc[0]
    d = df[df["style"] == style]
    table = d.assign(cell=d.apply(_cell, axis=1)).pivot_table(
        index=["height_factor", "leg"], columns="engine", values="cell", aggfunc="first")
    table = table[[e for e in dict.fromkeys(d["engine"])]]
    table.columns.name = None
    return table


def requested_speed(style: str) -> float:
    """The forward speed a style asks for (m/s, its file's default; negative walks backwards)."""
    import json

    from ..data import controller_path
    return float(json.loads(Path(controller_path(style)).read_text())["defaults"]["speed"])


def figure(df: pd.DataFrame, style: str | None = None):
    """One panel per engine: height factor x leg ratio, coloured by the mean speed of a walk, hatched grey
    where the character fell (labelled with the fall time)."""
    import matplotlib.pyplot as plt

    style = style if style is not None else df["style"].iloc[0]
    d = df[df["style"] == style]
    engines = list(dict.fromkeys(d["engine"]))
    heights = sorted(d["height_factor"].unique())
    legs = sorted(d["leg"].unique())
    speeds = d.loc[d["walks"], "speed"]
    vmin, vmax = (float(speeds.min()), float(speeds.max())) if len(speeds.dropna()) else (0.0, 1.0)
    fig, axes = plt.subplots(1, len(engines), figsize=(2.2 * len(engines) + 1.0, 3.2), squeeze=False,
                             constrained_layout=True)
    image = None
    for ax, e in zip(axes[0], engines):
        grid = np.full((len(heights), len(legs)), np.nan)
        for r in d[d["engine"] == e].itertuples():
            i, j = heights.index(r.height_factor), legs.index(r.leg)
            if r.walks:
                grid[i, j] = r.speed
                ax.text(j, i, f"{r.speed:.2f}", ha="center", va="center", fontsize=7,
                        bbox=dict(boxstyle="round,pad=0.15", facecolor="white", alpha=0.7, linewidth=0))
            else:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85", hatch="///",
                                           edgecolor="0.6"))
                label = f"fell\n{r.fall_time:.1f} s" if math.isfinite(r.fall_time) else "fell"
                ax.text(j, i, label, ha="center", va="center", fontsize=6)
        image = ax.imshow(grid, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        ax.set_xticks(range(len(legs)), [f"{v:g}" for v in legs])
        ax.set_yticks(range(len(heights)), [f"{v:g}" for v in heights])
        ax.set_title(e, fontsize=9)
        ax.set_xlabel("leg ratio")
    axes[0][0].set_ylabel("height / instant's")
    if image is not None:
        fig.colorbar(image, ax=axes[0].tolist(), label="mean speed (m/s)", shrink=0.8)
    fig.suptitle(f"{style} on generated characters: walks (speed) or falls", fontsize=10)
    return fig
