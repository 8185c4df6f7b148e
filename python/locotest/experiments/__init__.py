"""The LocoTest evaluation as functions that return tidy tables (pandas), for any character.

Every function runs its walks through one :class:`~locotest.experiments.runner.Sweep` (all local cores,
a tqdm bar, a disk cache keyed by the full configuration and the build), so tables that share runs (the
style outcomes and the deviation table, say) compute each walk once.

- :func:`style_outcomes`: which styles walk, steps, speed and step duration per engine;
- :func:`deviation`: the study's Table 5, distance of each engine's walk to a baseline engine;
- :func:`timestep_stability`: Table 6, the three time-step bounds per engine;
- :func:`push_recovery`: Table 7, distances after a push;
- :func:`timing`: Table 8, wall time of one 0.5 ms step for 1, 10, 100 characters;
- :mod:`~locotest.experiments.proportions`: the styles on generated characters of other heights and legs.
- :func:`robustness_map`: the largest push survived per engine, direction and onset phase (robustness.py);
- :func:`sensitivity`: one-at-a-time and Sobol sensitivity of the walk to each engine's knobs (knobs.py).

Every :class:`Sweep` runs on local processes or a Dask cluster and keeps a tidy table of its runs.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from .. import analysis, engines as available_engines
from ..data import original
from .jobs import distance, run_walk, walk_config, walk_measures
from .runner import Sweep
from .robustness import robustness_map, robustness_summary
from .knobs import Knob, engine_knobs, sensitivity

STUDY_STYLES = list(original()["styles"]["instant"])


def _engines(engines):
    return list(engines) if engines is not None else available_engines()


def _sweep(sweep):
    return sweep if sweep is not None else Sweep()


def style_outcomes(character: str = "instant", engines: Sequence[str] | None = None,
                   styles: Sequence[str] = STUDY_STYLES, seconds: float = 30.0, baseline: str = "ode",
                   first_step: int = analysis.SPEED_STEPS[0], last_step: int = analysis.SPEED_STEPS[1],
                   sweep: Sweep | None = None) -> pd.DataFrame:
    """Per engine and style: walks or falls (and when), gait steps taken, mean speed and step duration over
    gait steps first_step..last_step (5-25, the original's measure), and the motion distance to the baseline
    engine's walk."""
    engines = _engines(engines)
    cfgs = [walk_config(e, character, s, seconds) for e in engines for s in styles]
    res = dict(zip([(c["engine"], c["style"]) for c in cfgs], _sweep(sweep).run(run_walk, cfgs, "walks")))
    rows = []
    for e in engines:
        for s in styles:
            r = res[e, s]
            m = walk_measures(r, first_step, last_step)
            ref = res.get((baseline, s))
            rows.append(dict(character=character, engine=e, style=s, walks=not r["fell"],
                             fall_time=r["fall_time"], diverged=r["diverged"], gait_steps=r["gait_steps"],
                             speed=m["speed"], step_duration=m["step_duration"],
                             distance=distance(r, ref) if ref is not None and not r["fell"] and not ref["fell"]
                             else float("nan")))
    return pd.DataFrame(rows)


def deviation(character: str = "instant", engines: Sequence[str] | None = None,
              styles: Sequence[str] = STUDY_STYLES, baseline: str = "ode", seconds: float = 30.0,
              first_step: int = 5, steps: int = 10, hz: float = 30.0, sweep: Sweep | None = None) -> pd.DataFrame:
    """Table 5: the distance of every engine's walk of each style against the baseline engine's, over
    ``steps`` steps from step ``first_step``, sampled at ``hz``, normalised by the character height.
    Returns a style x engine table (NaN where either walk fell before the compared steps)."""
    engines = _engines(engines)
    if baseline not in engines:
        engines = [baseline] + engines
    need = max(seconds, (first_step + steps + 2) * 0.6 + 1.0)
    cfgs = [walk_config(e, character, s, need) for e in engines for s in styles]
    res = dict(zip([(c["engine"], c["style"]) for c in cfgs], _sweep(sweep).run(run_walk, cfgs, "walks")))
    table = pd.DataFrame(index=list(styles), columns=[e for e in engines if e != baseline], dtype=float)
    for s in styles:
        for e in table.columns:
            table.loc[s, e] = distance(res[e, s], res[baseline, s], first_step, steps, hz)
    table.index.name = "style"
    return table


def _probe(cfg: dict, reference: dict | None, bound: str, within: float, compare: tuple[int, int]) -> bool:
    r = run_walk(cfg)
    if bound == "stable":
        return not r["diverged"]
    if bound == "upright":
        return not r["fell"]
    if r["fell"] or reference is None:
        return False
    d = distance(r, reference, first_step=compare[0], steps=compare[1])
    return bool(np.isfinite(d) and d <= within)


def search_bound(job: dict) -> dict:
    """Largest dt (s) that passes one bound test, by bracketing then bisection.

    Bracketing doubles dt from ``dt0`` until a probe fails (or ``dt_max`` passes); bisection then halves the
    bracket until it is narrower than ``resolution``. Each probe is a whole walk of ``seconds``. This
    assumes one threshold per bound; the probes are returned so a non-monotone case can be seen.
    """
    base = dict(job["walk"])
    bound, dt0, dt_max, res = job["bound"], job["dt0"], job["dt_max"], job["resolution"]
    reference = run_walk(dict(base, dt=job["reference_dt"])) if bound == "motion" else None
    probes = []

    compare = tuple(job.get("compare", (5, 10)))

    def ok(dt):
        passed = _probe(dict(base, dt=dt), reference, bound, job.get("within", 0.1), compare)
        probes.append((dt, passed))
        return passed

    if not ok(dt0):
        return dict(job=job, bound_dt=float("nan"), probes=probes)
    lo, hi = dt0, None
    dt = dt0
    while hi is None:
        dt = min(dt * 2, dt_max)
        if ok(dt):
            lo = dt
            if dt >= dt_max:
                return dict(job=job, bound_dt=lo, probes=probes, capped=True)
        else:
            hi = dt
    while hi - lo > res:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return dict(job=job, bound_dt=lo, probes=probes)


def timestep_stability(character: str = "instant", engines: Sequence[str] | None = None, style: str = "normal",
                       seconds: float = 20.0, dt0: float = 0.0005, dt_max: float = 0.032,
                       resolution: float = 0.0001, within: float = 0.1,
                       sweep: Sweep | None = None, pd_mode: str = "explicit") -> pd.DataFrame:
    """Table 6, per engine: bound1 the largest dt with no blow-up (a non-finite state or a body over
    100 m/s) during the walk, bound2 the largest dt at which the character walks ``seconds`` without
    falling, bound3 the largest dt whose walk stays within ``within`` (the study's distance) of the
    ``dt0`` walk (in the same PD mode). Found by :func:`search_bound` to ``resolution`` seconds. ``pd_mode``
    is the controller's PD mode (docs/controller.md#pd-modes); the row says which."""
    engines = _engines(engines)
    # the motion bound compares ten steps from the fifth, or as many as a shorter probe walk holds
    compare = (5, max(2, min(10, int(seconds / 0.6) - 7)))
    # a blow-up often follows a fall, so the stability probe keeps running after the character falls
    jobs = [dict(walk=walk_config(e, character, style, seconds, stop_on_fall=(b != "stable"), pd=pd_mode), bound=b,
                 dt0=dt0,
                 dt_max=dt_max,
                 resolution=resolution, reference_dt=dt0, within=within, compare=compare)
            for e in engines for b in ("stable", "upright", "motion")]
    out = _sweep(sweep).run(search_bound, jobs, "dt bounds")
    rows = {}
    for j, r in zip(jobs, out):
        row = rows.setdefault(j["walk"]["engine"], dict(engine=j["walk"]["engine"], character=character, pd=pd_mode))
        key = {"stable": "bound1_stable_ms", "upright": "bound2_no_fall_ms", "motion": "bound3_motion_ms"}[j["bound"]]
        row[key] = r["bound_dt"] * 1e3
        row[key.replace("_ms", "_capped")] = bool(r.get("capped", False))
    return pd.DataFrame(list(rows.values()))


def push_recovery(character: str = "instant", engines: Sequence[str] | None = None, style: str = "normal",
                  force: Sequence[float] = (150.0, 0.0, -250.0), body: str = "torso", cycle: int = 10,
                  duration: float = 0.2, seconds: float | None = None, hz: float = 30.0,
                  sweep: Sweep | None = None) -> pd.DataFrame:
    """Table 7: a world-frame push (default 250 N backwards, 150 N to the left) for ``duration`` s at the
    start of cycle ``cycle`` (cycles counted from 1, as the study does), then the distance of cycles
    (c, c+1) and (c+4, c+5) to the cycles (c-2, c-1) before the push, for the feet and for all links."""
    engines = _engines(engines)
    onset = cycle - 1  # 0-based index of the pushed step
    secs = seconds if seconds is not None else (cycle + 8) * 0.6 + 1.0
    cfgs = [walk_config(e, character, style, secs, hz=hz,
                        push=dict(body=body, force=list(force), duration=duration, onset_step=onset))
            for e in engines]
    rows = []
    for e, r in zip(engines, _sweep(sweep).run(run_walk, cfgs, "pushes")):
        row = dict(engine=e, character=character, body=body, force=tuple(force), cycle=cycle, recovers=not r["fell"],
                   fall_time=r["fall_time"])
        feet = list(r["foot_bodies"])
        rec = r["recording"]
        before, after, later = (onset - 2, onset - 1), (onset, onset + 1), (onset + 4, onset + 5)
        for name, idx in (("feet", feet), ("all", None)):
            for label, rng in (("after", after), ("later", later)):
                try:
                    row[f"d_{label}_{name}"] = analysis.steps_distance(rec, rng, before, hz=hz, bodies=idx) \
                        if not r["fell"] else float("nan")
                except ValueError:
                    row[f"d_{label}_{name}"] = float("nan")
        rows.append(row)
    return pd.DataFrame(rows)


def timing(engines: Sequence[str] | None = None, counts: Iterable[int] = (1, 10, 100), character: str = "bipv3",
           style: str = "normal", steps: int = 2000, repeats: int = 5, dt: float = 0.0005,
           threads: Iterable[int] = (1, 0)) -> pd.DataFrame:
    """Table 8: median wall time of one step (µs) of a world of n walking characters, per engine, on one
    thread and on every core (``threads`` 0), with the bare engine beside it.

    The measurement is ``locotest bench``'s (:func:`locotest.bench.measure_engine`): the same character
    grid, the same slices (``steps`` for one character, fewer for many, never under 100) timed in turns with
    the bare engine replaying the same torques. Runs in this process, one engine at a time (timings must not
    share the machine with each other)."""
    import os

    from ..bench import measure_engine
    engines = _engines(engines)
    cores = os.cpu_count() or 1
    thread_counts = sorted({cores if int(t) == 0 else int(t) for t in threads})
    rows = []
    for e in engines:
        for r in measure_engine(e, character, [int(n) for n in counts], thread_counts, int(steps), int(repeats),
                                style=style, dt=dt):
            rows.append(dict(engine=e, characters=r["characters"], threads=r["threads"], us_per_step=r["us_per_step"],
                             us_per_character=r["us_per_character"], bare_us_per_step=r["bare_us_per_step"],
                             over_bare=r["over_bare"]))
    df = pd.DataFrame(rows).drop_duplicates(subset=["engine", "characters", "threads"])
    return df.reset_index(drop=True)


__all__ = ["Sweep", "style_outcomes", "deviation", "timestep_stability", "push_recovery", "timing",
           "run_walk", "walk_config", "search_bound", "STUDY_STYLES", "robustness_map", "robustness_summary",
           "sensitivity", "Knob", "engine_knobs"]
