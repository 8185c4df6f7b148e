"""``locotest proportions``: the styles on generated characters over heights and leg lengths, per engine."""
from __future__ import annotations

import time

from .args import add_cluster_arguments, float_in, int_in, output_file

HELP = ("styles on generated characters over heights and leg lengths, per engine (the 'proportions' section of "
        "docs/results.md with --markdown)")


def add_arguments(p) -> None:
    from ..experiments.proportions import HEIGHTS, LEGS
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


def run(a) -> None:
    """Runs the experiment as the options say, prints its Markdown, writes the figure and the section."""
    from .. import build_info
    from .. import engines as available_engines
    from ..experiments.proportions import character_grid, figure, proportions
    from ..experiments.runner import Sweep
    from ..report.proportions import section
    from ..results import machine, stamp, write_section

    command = "locotest " + " ".join(getattr(a, "argv", None) or ["proportions"])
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
        raise SystemExit(f"locotest proportions: {e}")
    elapsed = time.perf_counter() - t0
    lines = section(df, command, a.seconds, 5, last, elapsed, gain_scale=gain_scale, gain_rule=a.gain_rule)
    print("\n".join(lines))
    if a.figure:
        from .. import plotting
        plotting.save(figure(df), a.figure)
    if a.markdown:
        body = [lines[0], "", stamp(build_info(), machine())] + lines[1:]
        write_section("proportions", "\n".join(body), a.markdown)
        print(f"results: {a.markdown} (section 'proportions')")
