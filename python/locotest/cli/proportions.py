"""``locotest proportions``: the styles on generated characters over heights and leg lengths, per engine."""
from __future__ import annotations

import time

import argparse

from .args import add_cluster_arguments, engine_list, float_in, float_list, int_in, output_file, style_list
from .common import engines_arg, make_sweep

HELP = ("styles on generated characters over heights and leg lengths, per engine (the 'proportions' section of "
        "docs/results.md with --markdown)")


def add_arguments(p) -> None:
    from ..experiments.proportions import HEIGHTS, LEGS
    p.add_argument("--engines", type=engine_list, default="all",
                   help="comma-separated engine names (default: every engine)")
    p.add_argument("--styles", type=style_list, default="normal", help="comma-separated styles (default: normal)")
    p.add_argument("--heights", type=float_list(0.01, 100), default=",".join(f"{v:g}" for v in HEIGHTS),
                   help="height factors (x instant's height)")
    p.add_argument("--legs", type=float_list(0.01, 100), default=",".join(f"{v:g}" for v in LEGS),
                   help="leg ratios (x instant's thigh and shin)")
    p.add_argument("--seconds", type=float_in(0, 86400, low_open=True), default=20.0)
    p.add_argument("--gain-scale", dest="gain_scale", type=gain_scale_arg, default="auto",
                   help="auto (the mass ratio, default), none, or a factor")
    p.add_argument("--gain-rule", dest="gain_rule", default="proportional", choices=("proportional", "editor"))
    p.add_argument("--processes", type=int_in(1, 1024), default=None)
    add_cluster_arguments(p)
    p.add_argument("--no-cache", action="store_true")
    p.add_argument("--figure", type=output_file, default=None, help="also save the figure of the first style here (PNG)")
    p.add_argument("--markdown", type=output_file, default=None, metavar="FILE",
                   help="write the 'proportions' section of this results file (e.g. docs/results.md)")


def gain_scale_arg(s: str):
    """auto, none, or a factor > 0."""
    if s in ("auto", "none"):
        return s
    try:
        v = float(s)
    except ValueError:
        v = float("nan")
    if not (0 < v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected auto, none or a number > 0, got {s!r}")
    return v


def check(p, a) -> None:
    # every character of the grid is built (in memory) before any walk: a height or leg ratio that
    # make_character refuses is a usage error naming the option, not a failed walk
    from ..character_generator import make_character
    from ..experiments.proportions import character_grid
    for ch in character_grid(a.heights, a.legs):
        try:
            make_character(name="check", **ch["params"])
        except (ValueError, TypeError) as e:
            p.error(f"argument --heights/--legs: height factor {ch['height_factor']:g} with leg ratio "
                    f"{ch['leg']:g} builds no character: {e}")


def run(a) -> None:
    """Runs the experiment as the options say, prints its Markdown, writes the figure and the section."""
    from .. import build_info
    from ..experiments.proportions import character_grid, figure, proportions
    from ..report.proportions import section
    from ..results import machine, stamp, write_section

    command = "locotest " + " ".join(getattr(a, "argv", None) or ["proportions"])
    engines = engines_arg(a.engines)

    def numbers(v):  # a list from the command line, the comma-separated text from a script
        return [float(x) for x in v.split(",")] if isinstance(v, str) else [float(x) for x in v]
    grid = character_grid(numbers(a.heights), numbers(a.legs))
    styles = [s.strip() for s in a.styles.split(",")] if isinstance(a.styles, str) else list(a.styles)
    last = max(6, min(25, int(a.seconds / 0.6) - 3))
    gain_scale = None if a.gain_scale == "none" else "auto" if a.gain_scale == "auto" else float(a.gain_scale)
    t0 = time.perf_counter()
    with make_sweep(a) as sweep:
        df = proportions(engines, styles, grid, a.seconds,
                         gain_scale=gain_scale, gain_rule=a.gain_rule, last_step=last, sweep=sweep)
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
