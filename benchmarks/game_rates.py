"""The controller at game rates: each style, engine and PD mode walked at each time step, 20 s or until it falls.

For every run: whether it walked 20 s (else when it fell, or that it blew up), the mean speed (gait steps 5-25,
NaN when the walk is shorter), the mean step duration, the study's distance to the same engine's explicit walk
at 0.5 ms (gait steps 5-14 / height, NaN when either walk is too short), and the cost per simulated second
(wall time, one process). Writes the `game-rates` section of docs/results.md.

    python benchmarks/game_rates.py                       # the normal walk, every engine, explicit and stable
    python benchmarks/game_rates.py --styles all --modes explicit,stable,engine
"""
from __future__ import annotations

import argparse
import math
import shlex
import sys
import time

import locotest
from locotest import analysis

DTS_MS = (0.5, 2.0, 4.17, 8.33, 16.7)


def walk(engine: str, style: str, pd: str, dt: float, seconds: float):
    w = locotest.World(engine=engine, dt=dt)
    try:
        c = w.add_character("instant", controller=style, pd=pd)
    except ValueError as e:  # pd="engine" where the engine has no drive
        return dict(outcome="refused", note=str(e)), None
    rec = w.record(c, hz=30)
    t0 = time.perf_counter()
    try:
        r = w.run(seconds, stop_on_fall=True)
        outcome = f"fell at {r.fell[c]:.2f} s" if r.fell else "walks"
    except locotest.SimulationDivergedError:
        outcome = f"blew up at {w.time:.2f} s"
    wall = time.perf_counter() - t0
    ctl = w.controller(c)
    try:
        speed = analysis.mean_speed(rec)
    except ValueError:
        speed = math.nan
    step = w.time / ctl.cycle if ctl.cycle else math.nan
    return dict(outcome=outcome, speed=speed, step=step, cost=wall / max(w.time, 1e-9)), rec


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--engines", default="all")
    p.add_argument("--styles", default="normal", help="comma-separated, or 'all'")
    p.add_argument("--modes", default="explicit,stable")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--results", default="docs/results.md", help="results file ('' for none)")
    a = p.parse_args(argv)
    engines = locotest.engines() if a.engines == "all" else a.engines.split(",")
    styles = locotest.styles() if a.styles == "all" else a.styles.split(",")
    modes = a.modes.split(",")
    lines = ["| style | engine | pd | dt (ms) | outcome | mean speed (m/s) | step (s) | distance to explicit 0.5 ms | "
             "wall s per simulated s |", "|---|---|---|---|---|---|---|---|---|"]
    for style in styles:
        for engine in engines:
            ref, ref_rec = walk(engine, style, "explicit", 0.0005, a.seconds)
            for pd in modes:
                for dt_ms in DTS_MS:
                    if pd == "explicit" and dt_ms == 0.5:
                        row, rec = ref, ref_rec
                    else:
                        row, rec = walk(engine, style, pd, dt_ms / 1000, a.seconds)
                    if rec is None:
                        lines.append(f"| {style} | {engine} | {pd} | {dt_ms:g} | refused (no implicit drive) | | | | |")
                        continue
                    try:
                        dist = analysis.motion_distance(rec, ref_rec)
                    except ValueError:
                        dist = math.nan
                    f = lambda x, spec: "NaN" if x is None or not math.isfinite(x) else format(x, spec)  # noqa: E731
                    line = (f"| {style} | {engine} | {pd} | {dt_ms:g} | {row['outcome']} | {f(row['speed'], '.3f')} | "
                            f"{f(row['step'], '.3f')} | {f(dist, '.4f')} | {f(row['cost'], '.3f')} |")
                    lines.append(line)
                    print(line, flush=True)
    if a.results:
        from locotest import build_info
        from locotest.results import machine, stamp, write_section
        command = "python benchmarks/game_rates.py " + shlex.join(argv if argv is not None else sys.argv[1:])
        body = ["## The controller at game rates", "", stamp(build_info(), machine()), "",
                f"Written by `{command.strip()}`.", "",
                "The normal walk of `instant` (and any styles asked for) for 20 s at each time step, per engine and "
                "PD mode (docs/controller.md#pd-modes). Distance: the study's measure (gait steps 5-14, divided by "
                "the height) to the same engine's explicit walk at 0.5 ms; NaN where either walk is too short. "
                "Wall time per simulated second: one process, the machine shared.", "", "\n".join(lines)]
        write_section("game-rates", "\n".join(body), a.results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
