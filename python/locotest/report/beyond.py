"""Beyond the study: the robustness map and the engine-knob sensitivity, as a report section.

``locotest report`` adds this section (at its ``--quick`` or full size), and ``examples/beyond_study.py``
writes it alone into the ``robustness-sensitivity`` section of docs/results.md. Both sizes are stated in
:data:`SIZES`; every figure in the text comes from the run.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from .. import build_info
from ..experiments import knobs as kn
from ..experiments import robustness as rb
from ..experiments.runner import Sweep
from ..experiments.tidy import write_parquet
from ..results import machine, markdown_table, stamp, write_section

SIZES = {
    # quick: a smoke-sized map and sample (three knobs), to keep `locotest report --quick` short
    "quick": dict(robustness=dict(directions=4, phases=1, grid=tuple(float(m) for m in range(200, 1201, 200)),
                                  bisections=1, onset_step=4, window=2.5),
                  sensitivity=dict(n=2, seconds=5.0, first_step=3, steps=3),
                  knobs=("dt", "friction", "iterations")),
    # full: 16 directions (robustness_map's default) x 4 onset phases to 25 N, and 16 Sobol base samples per
    # engine over all its knobs
    "full": dict(robustness=dict(directions=16, phases=4, grid=tuple(float(m) for m in range(100, 1201, 100)),
                                 bisections=2, onset_step=6, window=4.0),
                 sensitivity=dict(n=16, seconds=8.0, first_step=4, steps=6),
                 knobs=None),
}

SECTION = "robustness-sensitivity"


def _fmt_table(df: pd.DataFrame, spec: str = ".3g") -> str:
    return markdown_table(df, spec=spec)


def robustness_text(df: pd.DataFrame, summary: pd.DataFrame, cfg: dict, seconds: float) -> list[str]:
    grid = list(cfg["grid"])
    res = (grid[1] - grid[0]) / 2 ** cfg["bisections"] if len(grid) > 1 else float("nan")
    lines = ["### Robustness map (largest push survived)", "",
             f"The normal walk on each engine is pushed on the torso for 0.2 s, in gait step {cfg['onset_step']} "
             f"(counted from 0) at {cfg['phases']} onset phase(s) per step, from {cfg['directions']} horizontal "
             f"directions (0° forward, 90° to the character's left); it survives when it does not fall within "
             f"{cfg['window']:g} s of the push's start. Magnitudes go up the grid {grid[0]:g}, {grid[1]:g}, ... "
             f"{grid[-1]:g} N to the first failure, then {cfg['bisections']} bisection(s) (bracket {res:g} N): "
             "`survived` is the largest tried magnitude below which every tried magnitude survived, "
             "`first_fail` the smallest that failed (the edge is chaotic: a few newtons can flip a walk, so "
             "this is a lower bound, the same on every run). The one number per engine is the mean survived "
             f"impulse (N s) over all cells. Computed in {seconds:.0f} s.", "",
             _fmt_table(summary), "",
             "Survived / first failing magnitude (N) per engine, onset phase and direction:", "",
             _fmt_table(rb.robustness_table(df), spec=".0f"), ""]
    return lines


def sensitivity_text(sens: dict[str, pd.DataFrame], cfg: dict, seconds: float, engines: Sequence[str],
                     subset: Sequence[str] | None = None) -> list[str]:
    which = "Each engine's knobs" if subset is None else f"The knobs {', '.join(subset)} (where the engine has them)"
    lines = ["### Engine-knob sensitivity", "",
             f"{which} over the ranges below (the others at the default), the normal walk of "
             f"{cfg['seconds']:g} s: `distance` is the study's motion distance to the engine's own default walk "
             f"over gait steps {cfg['first_step']}-{cfg['first_step'] + cfg['steps'] - 1}, `speed` the root's "
             "displacement along +z from 2 s to the end (or the fall) over the time, `fell` 1 for a fall. "
             f"Sobol indices (SALib, Saltelli sampling, {cfg['n']} base samples, n (k + 2) walks for k knobs; "
             "a fallen walk enters the distance with the sample's largest distance) rank the knobs by the "
             "distance's total index ST; `_conf` is the 95 % half-width of an index (SALib's bootstrap: with "
             "few base samples it is wide, and an index above 1 or below 0 is within its noise); `low`/`high` "
             "are the one-at-a-time walks at the ends of the range; "
             "the speed's elasticity is d ln(speed)/d ln(knob) between them (linear knobs: at the default). "
             f"Computed in {seconds:.0f} s.", ""]
    not_computed = sens["ranking"].attrs.get("not_computed", {})
    for e in engines:
        t = kn.ranking_table(sens["ranking"], e)
        lines += [f"**{e}**", "", _fmt_table(t), ""]
        # a measure that could not be computed is "–" in the table, and here is why
        for m, why in not_computed.get(e, {}).items():
            lines += [f"`{m}` not computed (–): {why}", ""]
    return lines


def closing_note(summary: pd.DataFrame, sens: dict[str, pd.DataFrame], engines: Sequence[str]) -> str:
    """What the tables show, in sentences drawn from them."""
    parts = []
    s = summary.dropna(subset=["mean_survived_impulse"])
    if len(s):
        best, worst = s.iloc[0], s.iloc[-1]
        parts.append(f"Most robust: {best['engine']} (mean survived impulse {best['mean_survived_impulse']:.0f} N s, "
                     f"weakest cell {best['min_survived_impulse']:.0f} N s); least robust: {worst['engine']} "
                     f"({worst['mean_survived_impulse']:.0f} N s, weakest cell {worst['min_survived_impulse']:.0f} N s "
                     f"at {worst['weakest_direction_deg']:.0f}°, phase {worst['weakest_phase']:.2f}).")
    none = [e for e in engines if e not in set(s["engine"])]
    if none:
        parts.append(f"No map for {', '.join(none)}: the unpushed walk falls.")
    r = sens["ranking"]
    top = []
    for e in engines:
        g = r[r["engine"] == e]
        if len(g) and "ST_distance" in g:
            k = g.iloc[0]
            sp = g.sort_values("ST_speed", ascending=False).iloc[0] if "ST_speed" in g else None
            text = (f"{e}: {k['knob']} (ST {k['ST_distance']:.2f} on the distance" if pd.notna(k["ST_distance"])
                    else f"{e}: – (the distance was not computed")
            if sp is not None:
                text += f"; {sp['knob']} on the speed, ST {sp['ST_speed']:.2f}"
            top.append(text + ")")
    if top:
        parts.append("The knob that moves the walk most, per engine: " + "; ".join(top) + ".")
    return " ".join(parts)


def build_section(out: str | Path | None, size: str = "quick", character: str = "instant",
                  engines: Sequence[str] | None = None, sweep: Sweep | None = None) -> dict:
    """Runs both analyses at ``size`` ('quick' or 'full'); writes the figures and the tidy runs
    (``beyond_runs.parquet``) into ``out`` when given. Returns the Markdown lines, the tables and timings."""
    from .. import engines as available_engines
    from ..plotting import save
    if size not in SIZES:
        raise ValueError(f"size must be one of {', '.join(SIZES)}, got {size!r}")
    engines = list(engines) if engines else available_engines()
    sweep = sweep if sweep is not None else Sweep()
    cfg = SIZES[size]
    mach = machine()
    t0 = time.perf_counter()
    before = set(sweep.tables)
    df = rb.robustness_map(character, engines, "normal", sweep=sweep, **cfg["robustness"])
    summary = rb.robustness_summary(df)
    t1 = time.perf_counter()
    knobs = None
    if cfg["knobs"] is not None:
        knobs = {e: [k for k in kn.engine_knobs(e) if k.name in cfg["knobs"]] for e in engines}
    sens = kn.sensitivity(character, engines, "normal", sweep=sweep, knobs=knobs, **cfg["sensitivity"])
    t2 = time.perf_counter()
    lines = ["## Beyond the study: robustness maps and engine-knob sensitivity" + (" (quick)" if size == "quick" else ""),
             ""]
    lines += robustness_text(df, summary, dict(cfg["robustness"]), t1 - t0)
    figs = []
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        save(rb.polar_figure(df), out / "robustness_polar.png")
        figs.append("robustness_polar.png")
        lines += ["![robustness map](robustness_polar.png)", ""]
    lines += sensitivity_text(sens, dict(cfg["sensitivity"]), t2 - t1, engines, cfg["knobs"])
    if out is not None:
        for e in engines:
            save(kn.tornado_figure(sens["oat"], e), out / f"tornado_{e}.png")
            figs.append(f"tornado_{e}.png")
            lines += [f"![tornado {e}](tornado_{e}.png)", ""]
        tidy = pd.concat([t for k, t in sweep.tables.items() if k not in before] or [pd.DataFrame()],
                         ignore_index=True)
        write_parquet(tidy, out / "beyond_runs.parquet")
        df.drop(columns=[]).to_csv(out / "robustness.csv", index=False)
        sens["ranking"].to_csv(out / "sensitivity.csv", index=False)
    lines += [closing_note(summary, sens, engines), ""]
    return dict(lines=lines, map=df, summary=summary, sensitivity=sens, seconds=t2 - t0, figures=figs, size=size,
                machine=mach,
                robustness_seconds=t1 - t0, sensitivity_seconds=t2 - t1)


def describe(size: str) -> str:
    """The size in words: the map's grid and the sensitivity's sample."""
    r, k = SIZES[size]["robustness"], SIZES[size]["sensitivity"]
    g = r["grid"]
    return (f"map: {r['directions']} directions x {r['phases']} onset phase(s), grid {g[0]:g}-{g[-1]:g} N step "
            f"{g[1] - g[0]:g}, {r['bisections']} bisection(s), fall window {r['window']:g} s; sensitivity: "
            f"{k['n']} Sobol base samples, walks of {k['seconds']:g} s, "
            + ("every knob" if SIZES[size]["knobs"] is None else "knobs " + ", ".join(SIZES[size]["knobs"])))


def _walk_seconds(r: dict) -> float:
    # simulated seconds of one probe walk: to the onset step (steps of about 0.6 s) and the window after it
    return (r["onset_step"] + 1) * 0.6 + r["window"]


def estimate_seconds(section: dict, size: str = "full") -> float:
    """The run time of ``size`` at the pace of this section's run: its wall seconds per simulated second of
    walk, times the walks ``size`` plans (for the map, the probes a cell needs to reach this run's survived
    magnitudes on the other grid, plus the bisections)."""
    done, want = SIZES[section["size"]], SIZES[size]
    df = section["map"]
    mapped = df[df["walks_unpushed"]]
    probes_done = float(mapped["probes"].sum()) + df["engine"].nunique()
    pace_map = section["robustness_seconds"] / max(1e-9, probes_done * _walk_seconds(done["robustness"]))
    r = want["robustness"]
    g = np.asarray(r["grid"])
    per_cell = np.mean([np.searchsorted(g, v, side="right") + 1 + r["bisections"] for v in mapped["survived_n"]]) \
        if len(mapped) else len(g)
    cells = df["engine"].nunique() * r["directions"] * r["phases"]
    t_map = pace_map * _walk_seconds(r) * (cells * per_cell + df["engine"].nunique())
    oat = section["sensitivity"]["oat"]
    k_done = oat.groupby("engine").size()
    n_done = done["sensitivity"]["n"]
    walks_done = float(sum(1 + 2 * k + n_done * (k + 2) for k in k_done))
    pace_sens = section["sensitivity_seconds"] / max(1e-9, walks_done * done["sensitivity"]["seconds"])
    engines = list(k_done.index)
    k_want = [len(kn.engine_knobs(e)) if want["knobs"] is None else
              len([k for k in kn.engine_knobs(e) if k.name in want["knobs"]]) for e in engines]
    walks_want = sum(1 + 2 * k + want["sensitivity"]["n"] * (k + 2) for k in k_want)
    return float(t_map + pace_sens * walks_want * want["sensitivity"]["seconds"])


def write_results(section: dict, size: str, path: str | Path, command: str) -> Path:
    """The section (no figures) as ``robustness-sensitivity`` in a results file, stamped."""
    body = [section["lines"][0], "",
            f"Written by `{command}` ({size} size: {describe(size)}) in {section['seconds']:.0f} s "
            f"(robustness {section['robustness_seconds']:.0f} s, sensitivity {section['sensitivity_seconds']:.0f} s) "
            "on the machine below.",
            "", stamp(build_info(), section.get("machine") or machine()), ""]
    if size != "full":
        body[2] += (f" At this run's pace the full size (`python examples/beyond_study.py`: {describe('full')}) "
                    f"would take about {estimate_seconds(section) / 60:.0f} min.")
    for line in section["lines"][1:]:
        if line.startswith("!["):
            continue
        body.append(line)
    text = "\n".join(body)
    while "\n\n\n" in text:
        text = text.replace("\n\n\n", "\n\n")
    return write_section(SECTION, text, path)
