"""``locotest robustness``: the largest push survived per engine, direction and onset phase."""
from __future__ import annotations

import argparse

from .args import float_in, int_in, positive_int, style_name
from .common import add_sweep_arguments, analysis_out, engines_arg, make_sweep, save_runs, show, table

HELP = "robustness map: the largest push survived per engine, direction and onset phase"


def grid_arg(s: str):
    """"100:1200:100" (first:last:step) or "100,200,400": the magnitudes (N) tried."""
    import numpy as np
    try:
        if ":" in s:
            lo, hi, step = (float(x) for x in s.split(":"))
            if step <= 0:
                raise ValueError
            return tuple(float(v) for v in np.arange(lo, hi + step / 2, step))
        return tuple(float(x) for x in s.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST:LAST:STEP or comma-separated magnitudes (N), got {s!r}") \
            from None


def add_arguments(p) -> None:
    from ..experiments.robustness import DEFAULT_GRID
    add_sweep_arguments(p)
    p.add_argument("--style", type=style_name, default="normal")
    p.add_argument("--directions", type=positive_int, default=16, help="horizontal directions (default 16)")
    p.add_argument("--phases", type=positive_int, default=4, help="onset phases per step (default 4)")
    p.add_argument("--body", default="torso", help="pushed body (default torso)")
    p.add_argument("--duration", type=float_in(0, 100, low_open=True), default=0.2, help="push duration (s)")
    p.add_argument("--onset-step", dest="onset_step", type=int_in(0, 10000), default=6, help="gait step pushed, from 0 (default 6)")
    p.add_argument("--window", type=float_in(0, 3600, low_open=True), default=4.0, help="seconds after the push within which a fall counts")
    p.add_argument("--grid", type=grid_arg, default=DEFAULT_GRID, metavar="FIRST:LAST:STEP",
                   help="magnitudes (N) tried up to the first failure (default 100:1200:100)")
    p.add_argument("--bisections", type=int_in(0, 30), default=3, help="halvings after the first failure (default 3)")
    p.add_argument("--out", default="out/robustness", help="folder for the figure, CSV and runs.parquet ('' for none)")


def run(a) -> None:
    from ..experiments import robustness as rb
    from ..plotting import save
    out = analysis_out(a)
    with make_sweep(a) as sweep:
        df = rb.robustness_map(a.character, engines_arg(a.engines), a.style, directions=a.directions,
                               phases=a.phases, body=a.body, duration=a.duration, onset_step=a.onset_step,
                               window=a.window, grid=a.grid, bisections=a.bisections, sweep=sweep)
        save_runs(sweep, a, out)
    print("largest push survived (N), survived / first failing, per engine, onset phase and direction:")
    show(rb.robustness_table(df), a)
    print()
    print(table(rb.robustness_summary(df)))
    if out is not None:
        save(rb.polar_figure(df), out / "robustness_polar.png")
        df.to_csv(out / "robustness.csv", index=False)
        print(f"figure: {out / 'robustness_polar.png'}")
