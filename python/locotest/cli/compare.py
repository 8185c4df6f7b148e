"""``locotest compare``: Table 5, the motion distance of every style on every engine to a baseline engine."""
from __future__ import annotations

from .args import engine_name, float_in, int_in, style_list
from .common import MAX_SECONDS, add_sweep_arguments, engines_arg, make_sweep, save_runs, show

HELP = "Table 5: motion distance of every style on every engine to a baseline engine"


def add_arguments(c) -> None:
    add_sweep_arguments(c)
    c.add_argument("--baseline", type=engine_name, default="ode")
    c.add_argument("--styles", type=style_list, default=None, help="comma-separated styles (default: the study's nine)")
    c.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=30.0)
    c.add_argument("--first-step", dest="first_step", type=int_in(0, 10_000), default=5,
                   help="first gait step compared")
    c.add_argument("--steps", type=int_in(1, 10_000), default=10, help="gait steps compared")


def run(a) -> None:
    from .. import experiments as ex
    styles = a.styles or ex.STUDY_STYLES
    with make_sweep(a) as sweep:
        df = ex.deviation(a.character, engines_arg(a.engines), styles, baseline=a.baseline, seconds=a.seconds,
                          first_step=a.first_step, steps=a.steps, sweep=sweep)
        save_runs(sweep, a)
    show(df, a, index=True)
