"""The report of ``locotest report``: the study's four tables on every engine installed, as Markdown, with
figures, then the experiments beyond it (their text in this package's other modules)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from .. import build_info, engines as available_engines
from .. import experiments as ex
from .. import plotting
from ..data import original
from ..experiments.jobs import run_walk, walk_config
from ..results import machine, markdown_table, stamp, write_section
from . import beyond
from . import proportions as proportions_text
from . import terrain as terrain_text

def study_note() -> str:
    """The LocoTest study's published figures, in a sentence (from data/original.json)."""
    st = original()["study"]
    d = st["distance_to_ode"]
    return ("The LocoTest study ran this controller on ODE, PhysX, Bullet and Vortex and found distances to ODE "
            f"of {d['bullet'][0]:.1e} to {d['bullet'][1]:.1e} for Bullet, {d['physx'][0]:.1e} to {d['physx'][1]:.1e} for PhysX, "
            f"{d['vortex'][0]:.1e} to {d['vortex'][1]:.1e} for Vortex (drake stands in its place here), and "
            f"{d['ode-quick'][0]:.1e} to {d['ode-quick'][1]:.1e} for ODE-quick; "
            f"{st['us_per_step_one_character']['ode'] / 1000:.3f} ms per 0.5 ms step for one character on ODE and "
            f"{'a' if st['threads_gain'] else 'no'} gain from threads.")


def study_row(dev: pd.DataFrame) -> pd.DataFrame:
    """Table 5's last row: the study's published range of distances to ODE under each engine that has one, and
    under drake Vortex's, the engine drake stands in for (data/original.json, study.stands_in_for)."""
    st = original()["study"]
    d, stands = st["distance_to_ode"], st.get("stands_in_for", {})
    row = {}
    for e in dev.columns:
        src = stands.get(e, e)
        if src in d:
            lo, hi = d[src]
            row[e] = (f"{src}: " if src != e else "") + f"{lo:.1e} to {hi:.1e}"
        else:
            row[e] = None
    out = pd.DataFrame([row], index=pd.Index(["study (LocoTest)"], name=dev.index.name))
    return pd.concat([dev.astype(object), out])


def original_note() -> str:
    """The original implementation's figures, in a sentence (from data/original.json)."""
    o = original()
    inst = o["styles"]["instant"]
    walking = [s for s in inst.values() if s["walks"]]
    quick = [s["distance_quick"] for s in inst.values() if "distance_quick" in s]
    cost = o["cost"]["us_per_step"]
    return ("Original implementation: cartwheel-3d's own C++ controller on its bundled ODE 0.9, measured on a "
            f"machine of this kind (the project's reference outcomes): instant walks {len(walking)} of the "
            f"{len(inst)} styles on ODE; normal {inst['normal']['speed']:.2f} m/s over steps 5-25, step "
            f"{inst['normal']['step_duration']:.3f} s; ODE-quick vs ODE distance {min(quick):.1e} to {max(quick):.1e}; "
            f"one BipV3 character costs {cost['ode']} µs per step with dWorldStep, {cost['ode-quick']} µs with "
            "dWorldQuickStep.")


def build_report(out: str | Path, quick: bool = False, character: str = "instant", engines=None,
                 processes: int | None = None, cache: str | None = "default",
                 results: str | Path | None = None, sweep: ex.Sweep | None = None) -> Path:
    """Runs the four experiments and writes ``report.md`` and figures into ``out``, and the tables into the
    ``report`` section of ``results`` (e.g. ``docs/results.md``; None for none), stamped with the build and
    the machine.

    ``quick`` shortens every run (8 steps compared instead of 10, shorter walks, a coarser dt search, 1 and
    10 characters in the timing) so the whole report fits in a few minutes on two cores. The robustness
    map and the knob sensitivity (:mod:`locotest.report.beyond`) follow, at their quick or full size, in their
    own section of ``results``. ``sweep`` runs everything (default: local processes, ``cache``); every
    run lands in ``out/runs.parquet``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    engines = list(engines) if engines else available_engines()
    sweep = sweep if sweep is not None else ex.Sweep(cache_dir=cache, processes=processes)
    t_start = time.perf_counter()
    styles = ex.STUDY_STYLES
    if quick:
        dev_kw = dict(seconds=9.5, first_step=5, steps=8)
        speed_steps = (5, 14)
        stab_kw = dict(seconds=8.0, resolution=0.0004, dt_max=0.016)
        push_kw = dict(seconds=10.5)
        counts, tsteps, reps = (1, 10), 400, 3
    else:
        dev_kw = dict(seconds=30.0, first_step=5, steps=10)
        speed_steps = (5, 25)
        stab_kw = dict(seconds=20.0, resolution=0.0001, dt_max=0.032)
        push_kw = dict(seconds=None)
        counts, tsteps, reps = (1, 10, 100), 2000, 5

    sections = [f"# locotest report{' (quick)' if quick else ''}", "",
                stamp(build_info(), machine()), "", f"Character: `{character}`; engines: {', '.join(engines)}.", "",
                study_note(), "", original_note(), ""]

    dev = ex.deviation(character, engines, styles, baseline="ode", sweep=sweep, **dev_kw)
    sections += ["## Motion deviation against ODE (Table 5)", "",
                 f"Distance of every link's centre of mass in the character root frame over {dev_kw['steps']} steps "
                 f"from step {dev_kw['first_step']}, 30 Hz, time-aligned by step, divided by the character height. "
                 "The last row is the study's published range per engine; under drake, Vortex's, whose place it "
                 "takes.", "",
                 markdown_table(study_row(dev), index=True, spec=".2e"), ""]
    plotting.save(plotting.deviation_heatmap(dev), out / "deviation.png")
    sections += ["![deviation](deviation.png)", ""]

    outcomes = ex.style_outcomes(character, engines, styles, seconds=dev_kw["seconds"], first_step=speed_steps[0],
                                 last_step=speed_steps[1], sweep=sweep)
    span = f"steps {speed_steps[0]}-{speed_steps[1]}"
    sections += ["## Walks per style and engine", "",
                 f"Mean speed: root displacement along +z over gait {span} over the time; "
                 "step duration over the same steps.", "",
                 markdown_table(outcomes.drop(columns=["character", "distance"])
                                .rename(columns={"speed": f"speed ({span})", "step_duration": f"step_duration ({span})"}),
                                spec=".3g"), ""]

    stab = ex.timestep_stability(character, engines, sweep=sweep, **stab_kw)
    ts = original()["timestep"]
    sections += ["## Stability against the time step (Table 6)", "",
                 "bound1: largest dt without a blow-up; bound2: largest dt at which the normal walk does not fall; "
                 "bound3: largest dt whose walk stays within 0.1 of the 0.5 ms walk. Bracketing by doubling from "
                 f"0.5 ms, then bisection to {stab_kw['resolution'] * 1e3:.2f} ms; walks of {stab_kw['seconds']:.0f} s; "
                 "'capped' means the search limit passed. The original on ODE 0.9 with instant: walks at "
                 f"{ts['walks_ms']['ode']} ms and falls at {ts['falls_ms']['ode']} ms with dWorldStep "
                 f"({ts['walks_ms']['ode-quick']} / {ts['falls_ms']['ode-quick']} ms with dWorldQuickStep), and blows up "
                 f"at {ts['blows_up_ms']:g} ms but not at {ts['stable_ms']:g} ms.", "",
                 markdown_table(stab.drop(columns=["character"]), spec=".3g"), ""]

    push_rows = []
    for side in (150.0, -150.0):
        push_rows.append(ex.push_recovery(character, engines, force=(side, 0.0, -250.0), sweep=sweep, **push_kw))
    push = pd.concat(push_rows, ignore_index=True)
    sections += ["## Push recovery (Table 7)", "",
                 "250 N backwards and 150 N sideways on the torso for 0.2 s at the start of cycle 10; distance of "
                 "cycles 10/11 (after) and 14/15 (later) to cycles 8/9, feet only and all links. The original "
                 "recovers from both pushes (pelvis lowest at "
                 f"{' m and '.join(str(h) for h in original()['push_recovery']['pelvis_lowest_m'])} m).", "",
                 markdown_table(push.drop(columns=["character", "body", "cycle"]), spec=".3g"), ""]

    sections += proportions_section(engines, quick, sweep, out)

    tim = ex.timing(engines, counts=counts, steps=tsteps, repeats=reps)
    sections += ["## Cost per step (Table 8)", "",
                 f"Median wall time of one 0.5 ms step over {reps} rounds, bipv3 normal walk, each character in an engine "
                 "world of its own, on one thread and on every core, beside the bare engine replaying the same torques "
                 "(the measurement of `locotest bench`).",
                 "", markdown_table(tim, spec=".4g"), ""]

    sections += terrain_section(character, engines, quick, sweep, out)

    # figures of the normal walk on every engine
    walks = {e: run_walk(walk_config(e, character, "normal", 8.0)) for e in engines}
    recs = {e: r["recording"] for e, r in walks.items()}
    names = next(iter(walks.values()))
    plotting.save(plotting.root_paths(recs), out / "root_paths.png")
    plotting.save(plotting.link_trajectories(recs, names["body_names"], first_step=5, steps=4), out / "links.png")
    plotting.save(plotting.joint_curves(recs, names["joint_names"], first_step=6, strides=2), out / "joints.png")
    plotting.save(plotting.gait_diagram(recs, seconds=4.0), out / "gait.png")
    plotting.save(plotting.snapshots(walks, times=(4.0, 4.2, 4.4, 4.6, 4.8)), out / "snapshots.png")
    sections += ["## Figures (normal walk)", "", "![root paths](root_paths.png)", "", "![links](links.png)", "",
                 "![joint angles](joints.png)", "", "![gait](gait.png)", "", "![snapshots](snapshots.png)", ""]
    size = "quick" if quick else "full"
    extra = beyond.build_section(out, size, character, engines, sweep)
    elapsed = time.perf_counter() - t_start
    path = out / "report.md"
    path.write_text("\n".join(sections + extra["lines"] + [f"Report computed in {elapsed:.0f} s."]) + "\n")
    sweep.save_tables(out)
    if results is not None:
        write_results_section(sections, quick, results, elapsed, cached=sweep.cache_dir is not None)
        beyond.write_results(extra, size, results, "locotest report --quick" if quick else "locotest report")
    for name, df in (("deviation", dev), ("outcomes", outcomes), ("stability", stab), ("push", push), ("timing", tim)):
        df.to_csv(out / f"{name}.csv")
    return path


def terrain_section(character: str, engines, quick: bool, sweep, out: Path) -> list[str]:
    """The normal walk on slopes and stairs (locotest.experiments.terrain) as report lines, its table in
    ``terrain.csv`` and its figure in ``terrain.png``."""
    from ..experiments import terrain as tx

    size = tx.QUICK if quick else tx.FULL
    df = tx.terrain_outcomes(engines, character=character, sweep=sweep, **size)
    plotting.save(tx.terrain_figure(df), out / "terrain.png")
    df.to_csv(out / "terrain.csv")
    return ["## Slopes and stairs", "", f"{terrain_text.DESCRIPTION} Walks of {size['seconds']:g} s; {len(df)} runs, "
            f"{df['wall_s'].sum():.0f} s of wall time in all.", "", terrain_text.markdown(df), "",
            terrain_text.summary(df), "",
            "![terrain](terrain.png)", ""]


def proportions_section(engines, quick: bool, sweep, out: Path) -> list[str]:
    """The normal walk on generated characters (locotest.experiments.proportions), with its figure; quick: the
    height extremes and the leg extremes only (four characters), walks of 10 s."""
    from ..experiments import proportions as prop
    t0 = time.perf_counter()
    grid, seconds, last = (prop.quick_grid(), 10.0, 14) if quick else (prop.character_grid(), 20.0, 25)
    df = prop.proportions(engines, ("normal",), grid, seconds, last_step=last, sweep=sweep)
    lines = proportions_text.section(df, f"locotest report{' --quick' if quick else ''}", seconds, 5, last,
                         time.perf_counter() - t0)
    plotting.save(prop.figure(df), out / "proportions.png")
    df.to_csv(out / "proportions.csv")
    return lines + ["![proportions](proportions.png)", ""]


# the quick report is the one a user runs to see every table on a 2-core machine: it must fit in ten minutes
QUICK_TARGET_SECONDS = 600.0


def run_time_line(elapsed: float, quick: bool, cached: bool) -> str:
    """How long the report took to compute, against the quick report's target (a benchmark, not a test)."""
    how = "reading what it could from the result cache" if cached else "every run computed afresh (--no-cache)"
    line = f"Computed in {elapsed:.0f} s on the machine above, {how}"
    if not quick:
        return line + "."
    if cached:
        return line + f"; the quick report's target (under {QUICK_TARGET_SECONDS:.0f} s) is judged without the cache."
    met = "met" if elapsed < QUICK_TARGET_SECONDS else "**not met**"
    return line + f"; the quick report's target, under {QUICK_TARGET_SECONDS:.0f} s: {met}."


def write_results_section(sections: list[str], quick: bool, path: str | Path, elapsed: float | None = None,
                          cached: bool = True) -> Path:
    """The report's tables (no figures) as the ``report`` section of a results file, with the run's time."""
    command = "locotest report --quick" if quick else "locotest report"
    body = [f"## The LocoTest tables{' (quick runs)' if quick else ''}", "",
            f"Written by `{command}`{'; quick: shorter walks, 8 steps compared, a coarser dt search, 1 and 10 characters timed' if quick else ''}."]
    if elapsed is not None:
        body += ["", run_time_line(elapsed, quick, cached)]
    for line in sections[1:]:
        if line.startswith("![") or line.startswith("Report computed in") or line == "## Figures (normal walk)":
            continue
        body.append("#" + line if line.startswith("## ") else line)
    text = "\n".join(body)
    while "\n\n\n" in text:
        text = text.replace("\n\n\n", "\n\n")
    return write_section("report", text, path)
