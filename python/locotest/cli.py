"""The ``locotest`` command line: walk, compare, stability, push, bench, report."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cli_args import (character_name, engine_list, engine_name, float_in, input_file, int_in, int_list,
                       output_file, style_list, style_or_none)

# the longest walk a command runs (s): a day of simulated time
MAX_SECONDS = 86400.0


def _engines_arg(s):
    # --engines is parsed by engine_list already; a string still comes from callers of cmd_* in Python
    return engine_list(s) if s is None or isinstance(s, str) else s


def _common(p, engines=True):
    p.add_argument("--character", type=character_name, default="instant",
                   help="instant (the study's, default), bipv3, or a character file")
    if engines:
        p.add_argument("--engines", type=engine_list, default="all",
                       help="comma-separated engine names (default: every engine built)")
    p.add_argument("--processes", type=int_in(1, 1024), default=None, help="worker processes (default: every core)")
    p.add_argument("--no-cache", action="store_true", help="recompute instead of reading the result cache")
    p.add_argument("--csv", type=output_file, default=None, help="also write the table to this CSV file")


# the first probe of the time-step search (ms): experiments.timestep_stability's dt0
STABILITY_DT0_MS = 0.5


def _sweep(a):
    from .experiments import Sweep
    return Sweep(cache_dir=None if a.no_cache else "default", processes=a.processes)


def _show(df, a, index=False):
    from .report import markdown_table
    print(markdown_table(df, index=index))
    if getattr(a, "csv", None):
        df.to_csv(a.csv)


def cmd_walk(a):
    import locotest
    from locotest import gait
    w = locotest.World(engine=a.engine, dt=a.dt)
    c = w.add_character(a.character, controller=None if a.style == "none" else a.style)
    ctl = w.controller(c) if a.style != "none" else None
    if ctl is not None:
        for k in ("speed", "step_width", "cycle_duration", "heading"):
            v = getattr(a, k)
            if v is not None:
                setattr(ctl, k, v)
    rec = w.record(c, hz=30)
    res = w.run(a.seconds, progress=not a.quiet)
    s = gait.summarize(rec, ctl, fall_time=res.fell.get(c), physics_steps=res.physics_steps)
    print(gait.format_summary(s, engine=a.engine, style=a.style, character=a.character))
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"walk_{Path(a.character).stem}_{a.style}_{a.engine}.png"
        gait.plot_walk(rec, s, path, title=f"{a.character} / {a.style} on {a.engine}")
        print(f"plot: {path}")


def cmd_compare(a):
    from . import experiments as ex
    styles = a.styles or ex.STUDY_STYLES
    df = ex.deviation(a.character, _engines_arg(a.engines), styles, baseline=a.baseline, seconds=a.seconds,
                      first_step=a.first_step, steps=a.steps, sweep=_sweep(a))
    _show(df, a, index=True)


def cmd_stability(a):
    from . import experiments as ex
    df = ex.timestep_stability(a.character, _engines_arg(a.engines), seconds=a.seconds, resolution=a.resolution * 1e-3,
                               dt0=STABILITY_DT0_MS * 1e-3, dt_max=a.dt_max * 1e-3, sweep=_sweep(a))
    _show(df, a)


def cmd_push(a):
    from . import experiments as ex
    df = ex.push_recovery(a.character, _engines_arg(a.engines), force=(a.sideways, 0.0, -a.back), body=a.body,
                          cycle=a.cycle, duration=a.duration, sweep=_sweep(a))
    _show(df, a)


def cmd_bench(a):
    from . import bench
    bench.main(a)


def cmd_report(a):
    from .report import build_report
    results = Path(a.results) if a.results else None
    if results is not None and not results.parent.is_dir():
        print(f"no folder {results.parent}: the results file is not written")
        results = None
    path = build_report(a.out, quick=a.quick, character=a.character, engines=_engines_arg(a.engines),
                        processes=a.processes, cache=None if a.no_cache else "default", results=results)
    print(f"report: {path}")
    if results is not None:
        print(f"results: {results} (section 'report')")


def build_parser():
    import locotest
    p = argparse.ArgumentParser(prog="locotest", description="One walking controller, many physics engines: "
                                "walk, compare engines and reproduce the LocoTest study.")
    sub = p.add_subparsers(dest="command", required=True)

    w = sub.add_parser("walk", help="walk one style on one engine, print a summary and save a plot")
    w.add_argument("--engine", type=engine_name, default="ode", help=f"one of {', '.join(locotest.engines())}")
    w.add_argument("--style", type=style_or_none, default="normal",
                   help=f"one of {', '.join(locotest.styles())}, a controller file, or none")
    w.add_argument("--character", type=character_name, default="instant")
    w.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0)
    w.add_argument("--dt", type=float_in(0, 0.1, low_open=True), default=0.0005, help="physics step (s), (0, 0.1]")
    w.add_argument("--speed", type=float_in(-100, 100), default=None,
                   help="desired forward speed (m/s); default the style's")
    w.add_argument("--step-width", dest="step_width", type=float_in(0, 10), default=None)
    w.add_argument("--cycle-duration", dest="cycle_duration", type=float_in(0.01, 100), default=None,
                   help="step duration (s)")
    w.add_argument("--heading", type=float_in(-1000, 1000), default=None, help="requested heading (rad)")
    w.add_argument("--out", default="out", help="folder for the plot ('' for none)")
    w.add_argument("--quiet", action="store_true")
    w.set_defaults(fn=cmd_walk)

    c = sub.add_parser("compare", help="Table 5: motion distance of every style on every engine to a baseline engine")
    _common(c)
    c.add_argument("--baseline", type=engine_name, default="ode")
    c.add_argument("--styles", type=style_list, default=None, help="comma-separated styles (default: the study's nine)")
    c.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=30.0)
    c.add_argument("--first-step", dest="first_step", type=int_in(0, 10_000), default=5,
                   help="first gait step compared")
    c.add_argument("--steps", type=int_in(1, 10_000), default=10, help="gait steps compared")
    c.set_defaults(fn=cmd_compare)

    s = sub.add_parser("stability", help="Table 6: the largest stable, upright and faithful time steps per engine")
    _common(s)
    s.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0,
                   help="length of each probe walk")
    s.add_argument("--resolution", type=float_in(0.001, 100), default=0.1,
                   help="bisection resolution (ms), [0.001, 100]")
    s.add_argument("--dt-max", dest="dt_max", type=float_in(STABILITY_DT0_MS, 1000, low_open=True), default=32.0,
                   help=f"search limit (ms), above the first probe's {STABILITY_DT0_MS} ms, at most 1000")
    s.set_defaults(fn=cmd_stability)

    u = sub.add_parser("push", help="Table 7: push recovery of the normal walk")
    _common(u)
    u.add_argument("--back", type=float_in(-1e5, 1e5), default=250.0, help="backward force (N)")
    u.add_argument("--sideways", type=float_in(-1e5, 1e5), default=150.0, help="force to the character's left (N)")
    u.add_argument("--body", default="torso")
    u.add_argument("--cycle", type=int_in(3, 1000), default=10,
                   help="cycle (counted from 1) at whose start the push begins; at least 3, since the two before "
                   "it are the reference")
    u.add_argument("--duration", type=float_in(0, 60, low_open=True), default=0.2, help="push duration (s)")
    u.set_defaults(fn=cmd_push)

    b = sub.add_parser("bench", help="cost per step: engines x characters x threads, against the bare engine")
    b.add_argument("--engines", type=engine_list, default="all")
    b.add_argument("--characters", type=int_list(1, 10_000), default="1,10,100",
                   help="comma-separated character counts, each >= 1")
    b.add_argument("--threads", type=int_list(1, 256, allow_all=True), default="1,all",
                   help="comma-separated thread counts, each >= 1 ('all' = every core)")
    b.add_argument("--steps", type=int_in(1, 10_000_000), default=2000,
                   help="physics steps per timed slice of one character")
    b.add_argument("--repeats", type=int_in(1, 10_000), default=15,
                   help="timed rounds; every row gets one slice a round")
    b.add_argument("--character", type=character_name, default="bipv3")
    b.add_argument("--json", default="benchmarks/results/latest.json")
    b.add_argument("--markdown", nargs="?", type=output_file, const="docs/results.md", default=None, metavar="FILE",
                   help="also write the tables into the 'bench' section of this results file (default "
                   "docs/results.md)")
    b.add_argument("--from", dest="from_json", type=input_file, default=None, metavar="FILE",
                   help="measure nothing: render the tables of a stored run (its JSON) into --markdown")
    b.add_argument("--callgrind", action="store_true", help="also count instructions per step with valgrind")
    b.add_argument("--memory", action="store_true", help="also measure resident memory per character")
    b.add_argument("--soak", type=float_in(0, MAX_SECONDS), default=0.0,
                   help="also step one character this many wall seconds and "
                   "report RSS at start and end (e.g. 600)")
    b.set_defaults(fn=cmd_bench)

    r = sub.add_parser("report", help="all four tables as Markdown, with figures, into a folder")
    _common(r)
    r.add_argument("--out", default="report")
    r.add_argument("--quick", action="store_true", help="short runs: the whole report in a few minutes")
    r.add_argument("--results", default="docs/results.md", metavar="FILE",
                   help="also write the tables into the 'report' section of this results file, when its folder "
                   "exists (default docs/results.md; '' for none)")
    r.set_defaults(fn=cmd_report)
    return p


def _subparser(p, name):
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name]
    return p


def _check(p, args):
    # what one argument's type cannot see: how two arguments relate
    if args.command == "stability" and args.resolution >= args.dt_max - STABILITY_DT0_MS:
        _subparser(p, "stability").error(
            f"argument --resolution: expected less than --dt-max minus {STABILITY_DT0_MS} ms "
            f"({args.dt_max - STABILITY_DT0_MS:g} ms), got {args.resolution:g}")
    if args.command == "push":
        try:
            names = _body_names(args.character)
        except ValueError as e:
            _subparser(p, "push").error(f"argument --character: {e}")
        if args.body not in names:
            _subparser(p, "push").error(f"argument --body: unknown body {args.body!r}; {args.character} has: "
                                        f"{', '.join(names)}")


def _body_names(character: str) -> list[str]:
    import locotest
    return [b["name"] for b in locotest._core.character_model(locotest.character_path(character))["bodies"]]


def main(argv=None):
    p = build_parser()
    args = p.parse_args(argv)
    _check(p, args)
    try:
        args.fn(args)
    except (ValueError, FileNotFoundError) as e:
        # a user's mistake that only the library could see (a body name, a file's content): its message, no traceback
        print(f"locotest {args.command}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(f"locotest {args.command}: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    main()
