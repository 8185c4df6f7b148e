"""``locotest robustness``: the largest push survived per engine, direction and onset phase."""
from __future__ import annotations

import argparse

from .args import float_in, int_in, output_folder, positive_int, style_name
from .common import add_sweep_arguments, analysis_out, engines_arg, make_sweep, save_runs, show, table

HELP = "robustness map: the largest push survived per engine, direction and onset phase"


# the most magnitudes --grid may list (each may cost a walk per cell)
MAX_GRID = 10_000


def grid_arg(s: str):
    """"100:1200:100" (first:last:step) or "100,200,400": the magnitudes (N) tried, ascending and > 0; a
    refusal echoes what was typed."""
    import math

    import numpy as np
    form = "FIRST:LAST:STEP or comma-separated magnitudes (N)"
    try:
        if ":" in s:
            lo, hi, step = (float(x) for x in s.split(":"))
        else:
            values = [float(x) for x in s.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {form}, got {s!r}") from None
    if ":" in s:
        if not all(math.isfinite(v) for v in (lo, hi, step)):
            raise argparse.ArgumentTypeError(f"expected finite numbers in FIRST:LAST:STEP, got {s!r}")
        if step <= 0:
            raise argparse.ArgumentTypeError(f"expected a STEP > 0 in FIRST:LAST:STEP, got {s!r}")
        if lo <= 0:
            raise argparse.ArgumentTypeError(f"expected a FIRST > 0 N in FIRST:LAST:STEP, got {s!r}")
        if hi < lo:
            raise argparse.ArgumentTypeError(f"expected FIRST <= LAST in FIRST:LAST:STEP, got {s!r} "
                                             f"(did you mean {hi:g}:{lo:g}:{step:g}?)")
        if (hi - lo) / step + 1 > MAX_GRID:
            raise argparse.ArgumentTypeError(f"expected at most {MAX_GRID} magnitudes, got {s!r} "
                                             f"({math.floor((hi - lo) / step) + 1})")
        values = [float(v) for v in np.arange(lo, hi + step / 2, step)]
    if not values:
        raise argparse.ArgumentTypeError(f"expected {form}, got {s!r}")
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected finite magnitudes > 0 N, got {s!r}")
    if any(b <= a for a, b in zip(values, values[1:])):
        raise argparse.ArgumentTypeError(f"expected ascending magnitudes (N), got {s!r}")
    if len(values) > MAX_GRID:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_GRID} magnitudes, got {len(values)} in {s!r}")
    return tuple(values)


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
    p.add_argument("--out", type=output_folder, default="out/robustness",
                   help="folder for the figure, CSV and runs.parquet ('' for none)")


def check(p, a) -> None:
    # the pushed body is the character's: checked before any walk, as `locotest push` does
    from .push import check_body
    check_body(p, a)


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
