"""Does the controller generalise across proportions? The styles on generated characters, on every engine.

Coros et al. (2010) claim their controller works for characters of other proportions unchanged, the gains
rescaled by the mass ratio (as the original editor does when it rebuilds its character). This experiment
walks styles on characters from :func:`locotest.make_character` over a grid of heights (0.7 to 1.3 times
instant's) and leg lengths (thigh and shin together, at the same height), on each engine::

    from locotest.experiments import proportions
    df = proportions.proportions(engines=["ode", "bullet"], seconds=20.0)
    print(proportions.walk_map(df))          # height x leg ratio: walks, or when it fell, per engine
    print(proportions.edge_note(df))         # where generalisation breaks, and whether that depends on the engine

Every walk goes through the experiments' sweep runner (processes, progress bar, the result cache). The
command line writes the ``proportions`` section of docs/results.md::

    python -m locotest.experiments.proportions --engines all --markdown docs/results.md
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .. import SimulationDivergedError, World, analysis
from .. import engines as available_engines
from ..character_generator import INSTANT_HEIGHT, make_character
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
             gain_scale: float | str | None = "auto", gain_rule: str = "proportional", first_step: int = 5,
             last_step: int = 25) -> dict[str, Any]:
    """One walk of the experiment (a plain, picklable dict; its whole content keys the result cache)."""
    return dict(engine=engine, style=style, height_factor=character["height_factor"], leg=character["leg"],
                params=dict(character["params"]), seconds=float(seconds), dt=float(dt), gain_scale=gain_scale,
                gain_rule=gain_rule, first_step=int(first_step), last_step=int(last_step))


def run_character_walk(job: dict[str, Any]) -> dict[str, Any]:
    """Builds the job's character, walks the style on the engine until it falls or the time is up.

    Returns the outcome (``fell``, ``fall_time``, ``diverged``, ``gait_steps``), the mean ``speed`` and
    ``step_duration`` over gait steps first_step..last_step (NaN when fewer were taken), the character's
    ``height`` and ``mass``, and ``wall_seconds`` of the walk."""
    with tempfile.TemporaryDirectory(prefix="locotest-proportions-") as tmp:
        path = Path(tmp) / "character.json"
        spec = make_character(path, name="proportions", **job["params"])
        w = World(engine=job["engine"], dt=job["dt"])
        c = w.add_character(str(path), controller=job["style"], gain_scale=job["gain_scale"],
                            gain_rule=job["gain_rule"])
    rec = w.record(c, hz=30.0)
    diverged = False
    t0 = time.perf_counter()
    try:
        w.run(job["seconds"], stop_on_fall=True)
    except SimulationDivergedError:
        diverged = True
    wall = time.perf_counter() - t0
    try:
        speed = analysis.mean_speed(rec, job["first_step"], job["last_step"])
        duration = analysis.mean_step_duration(rec, job["first_step"], job["last_step"])
    except ValueError:
        speed = duration = float("nan")
    fell = bool(w.fallen(c) or diverged)
    return dict(fell=fell, fall_time=w.fall_time(c), diverged=diverged, gait_steps=int(w.controller(c).cycle),
                speed=float(speed) if not fell else float("nan"),
                step_duration=float(duration) if not fell else float("nan"),
                height=float(spec["height"]), mass=float(sum(b["mass"] for b in spec["bodies"])),
                simulated=float(w.time), wall_seconds=wall)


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
    jobs = [walk_job(e, s, ch, seconds, gain_scale=gain_scale, gain_rule=gain_rule, first_step=first_step,
                     last_step=last_step)
            for e in engines for s in styles for ch in grid]
    out = (sweep if sweep is not None else Sweep()).run(run_character_walk, jobs, "proportions")
    rows = []
    for j, r in zip(jobs, out):
        rows.append(dict(engine=j["engine"], style=j["style"], height_factor=j["height_factor"], leg=j["leg"],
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


def _walks(df: pd.DataFrame, engine: str, style: str) -> set[tuple[float, float]]:
    d = df[(df["engine"] == engine) & (df["style"] == style)]
    return {(r.height_factor, r.leg) for r in d.itertuples() if r.walks}


def edge_note(df: pd.DataFrame) -> str:
    """Where the controller's generalisation breaks on the grid, per style, and whether the edge depends on
    the engine (the characters that walk on some engines and fall on others)."""
    lines = []
    for style in dict.fromkeys(df["style"]):
        d = df[df["style"] == style]
        engines = list(dict.fromkeys(d["engine"]))
        chars = sorted({(r.height_factor, r.leg) for r in d.itertuples()})
        walks = {e: _walks(df, e, style) for e in engines}
        everywhere = [c for c in chars if all(c in walks[e] for e in engines)]
        nowhere = [c for c in chars if not any(c in walks[e] for e in engines)]
        split = [c for c in chars if c not in everywhere and c not in nowhere]

        def names(cs):
            return ", ".join(f"{h:g}x height / {leg:g}x legs" for h, leg in cs) or "none"

        if len(engines) == 1:
            part = [f"**{style}**: {len(everywhere)} of {len(chars)} characters walk on {engines[0]}"]
            if nowhere:
                part.append(f"falls: {names(nowhere)}")
        else:
            part = [f"**{style}**: {len(everywhere)} of {len(chars)} characters walk on every engine "
                    f"({', '.join(engines)})"]
            if nowhere:
                part.append(f"falls on every engine: {names(nowhere)}")
            if split:
                per = []
                for c in split:
                    ok = [e for e in engines if c in walks[e]]
                    per.append(f"{c[0]:g}x / {c[1]:g}x walks on {', '.join(ok)} only")
                part.append("the edge depends on the engine: " + "; ".join(per))
            else:
                part.append("the edge is the same on every engine")
        # a walk that stays up but hardly advances the way the style asks (styles that ask for no speed aside)
        direction = math.copysign(1.0, requested_speed(style)) if requested_speed(style) != 0 else 0.0
        ahead = d["speed"] * direction
        best = ahead[d["walks"]].max()
        if direction and math.isfinite(best) and best > 0:
            slow = [f"{r.height_factor:g}x / {r.leg:g}x on {r.engine} ({r.speed:+.2f} m/s)"
                    for r, a in zip(d.itertuples(), ahead) if r.walks and math.isfinite(a) and a < SLOW * best]
            if slow:
                part.append(f"stays up but makes under {SLOW:.0%} of the best walk's speed the way the style asks: "
                            + ", ".join(slow))
        lines.append("; ".join(part) + ".")
    return "\n\n".join(lines)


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


def _gains_text(gain_scale, gain_rule: str) -> str:
    if gain_scale is None:
        return "the styles unchanged, their PD gains as written (`gain_scale=None`)"
    what = ("kp and kd times the ratio" if gain_rule == "proportional"
            else "kp times the ratio, kd = 2 sqrt(kp), the editor's rule")
    if gain_scale == "auto":
        return (f"the styles unchanged but for their PD gains, rescaled by the mass ratio to instant "
                f"(`gain_scale=\"auto\"`, `gain_rule=\"{gain_rule}\"`: {what})")
    return f"the styles' PD gains times {gain_scale:g} (`gain_rule=\"{gain_rule}\"`: {what})"


def section(df: pd.DataFrame, command: str, seconds: float, first_step: int, last_step: int,
            elapsed: float, heading: str = "##", gain_scale: float | str | None = "auto",
            gain_rule: str = "proportional") -> list[str]:
    """Markdown lines of the experiment: how it was run, the table per style, the closing note."""
    walls = df.groupby("engine")["wall_seconds"].sum()
    lines = [f"{heading} Characters of other proportions", "",
             f"Written by `{command}`. Characters from `locotest.make_character` (the original editor's "
             "construction; 1x height and 1x legs is `instant`), the leg ratio scaling thigh and shin together "
             f"at the same height; {_gains_text(gain_scale, gain_rule)}. Walks of {seconds:g} s at dt 0.5 ms, "
             f"stopped at a fall; speed and step duration over gait steps {first_step}-{last_step}. "
             f"{len(df)} walks in {elapsed:.0f} s of wall time "
             f"({', '.join(f'{e} {walls[e]:.0f} s' for e in dict.fromkeys(df['engine']))} of stepping).", ""]
    for style in dict.fromkeys(df["style"]):
        from ..results import markdown_table
        masses = df[df["style"] == style].drop_duplicates(["height_factor", "leg"]).set_index(
            ["height_factor", "leg"])[["height", "mass"]]
        table = masses.join(walk_map(df, style))
        lines += [f"Style `{style}`: height (m) and mass (kg) of each character; per engine the mean speed and "
                  "step duration of its walk, or when it fell.", "", markdown_table(table, index=True, spec=".3g"), ""]
    lines += [edge_note(df), ""]
    return lines


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..cli_args import add_cluster_arguments, float_in, int_in, output_file
    """The command line's options (``python -m locotest.experiments.proportions``, ``locotest proportions``)."""
    p.add_argument("--engines", default="all", help="comma-separated engine names (default: every engine)")
    p.add_argument("--styles", default="normal", help="comma-separated styles (default: normal)")
    p.add_argument("--heights", default=",".join(f"{v:g}" for v in HEIGHTS), help="height factors")
    p.add_argument("--legs", default=",".join(f"{v:g}" for v in LEGS), help="leg ratios")
    p.add_argument("--seconds", type=float_in(0, 86400, low_open=True), default=20.0)
    p.add_argument("--gain-scale", dest="gain_scale", default="auto",
                   help="auto (the mass ratio, default), none, or a factor")
    p.add_argument("--gain-rule", dest="gain_rule", default="proportional", choices=("proportional", "editor"))
    p.add_argument("--processes", type=int_in(1, 1024), default=None)
    add_cluster_arguments(p)
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--figure", type=output_file, default=None, help="also save the figure of the first style here (PNG)")
    p.add_argument("--markdown", type=output_file, default=None, metavar="FILE",
                   help="write the 'proportions' section of this results file (e.g. docs/results.md)")


def run_args(a: argparse.Namespace, command: str) -> pd.DataFrame:
    """Runs the experiment as the options say, prints its Markdown, writes the figure and the section."""
    from .. import build_info
    from ..results import machine, stamp, write_section

    engines = available_engines() if a.engines == "all" else [e.strip() for e in a.engines.split(",")]
    unknown = [e for e in engines if e not in available_engines()]
    if unknown:
        raise SystemExit(f"unknown engine(s) {', '.join(unknown)}; available: {', '.join(available_engines())}")
    try:
        grid = character_grid([float(v) for v in a.heights.split(",")], [float(v) for v in a.legs.split(",")])
    except ValueError as e:
        raise SystemExit(f"--heights and --legs are comma-separated numbers: {e}")
    last = max(6, min(25, int(a.seconds / 0.6) - 3))
    if a.gain_scale in ("auto", "none"):
        gain_scale = None if a.gain_scale == "none" else "auto"
    else:
        try:
            gain_scale = float(a.gain_scale)
        except ValueError:
            raise SystemExit(f"--gain-scale must be auto, none or a number, got {a.gain_scale!r}")
    sweep = Sweep(cache_dir=None if a.no_cache else "default", processes=a.processes,
                  scheduler=getattr(a, "scheduler", None), workers=getattr(a, "workers", None))
    t0 = time.perf_counter()
    try:
        df = proportions(engines, [s.strip() for s in a.styles.split(",")], grid, a.seconds,
                         gain_scale=gain_scale, gain_rule=a.gain_rule, last_step=last, sweep=sweep)
    except ValueError as e:
        raise SystemExit(f"{command.split(' --')[0]}: {e}")
    elapsed = time.perf_counter() - t0
    lines = section(df, command.strip(), a.seconds, 5, last, elapsed, gain_scale=gain_scale, gain_rule=a.gain_rule)
    print("\n".join(lines))
    if a.figure:
        from .. import plotting
        plotting.save(figure(df), a.figure)
    if a.markdown:
        body = [lines[0], "", stamp(build_info(), machine())] + lines[1:]
        write_section("proportions", "\n".join(body), a.markdown)
        print(f"results: {a.markdown} (section 'proportions')")
    return df


def main(argv: Sequence[str] | None = None) -> None:
    prog = "python -m locotest.experiments.proportions"
    p = argparse.ArgumentParser(prog=prog, description="styles on generated characters over a grid of heights "
                                "and leg lengths, on every engine")
    add_arguments(p)
    argv = list(argv) if argv is not None else sys.argv[1:]
    run_args(p.parse_args(argv), " ".join([prog, *argv]))


if __name__ == "__main__":
    main()
