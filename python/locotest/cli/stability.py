"""``locotest stability``: Table 6, the largest stable, upright and faithful time steps per engine."""
from __future__ import annotations

from .args import float_in
from .common import MAX_SECONDS, add_sweep_arguments, engines_arg, make_sweep, save_runs, show

HELP = "Table 6: the largest stable, upright and faithful time steps per engine"
# the first probe of the time-step search (ms): experiments.timestep_stability's dt0
STABILITY_DT0_MS = 0.5


def add_arguments(s) -> None:
    add_sweep_arguments(s)
    s.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0,
                   help="length of each probe walk")
    s.add_argument("--resolution", type=float_in(0.001, 100), default=0.1,
                   help="bisection resolution (ms), [0.001, 100]")
    s.add_argument("--dt-max", dest="dt_max", type=float_in(STABILITY_DT0_MS, 1000, low_open=True), default=32.0,
                   help=f"search limit (ms), above the first probe's {STABILITY_DT0_MS} ms, at most 1000")
    s.add_argument("--pd", choices=("explicit", "stable", "engine"), default="explicit",
                   help="the controller's PD mode (docs/controller.md#pd-modes)")


def check(p, a) -> None:
    # what one argument's type cannot see: how two arguments relate
    if a.resolution >= a.dt_max - STABILITY_DT0_MS:
        p.error(f"argument --resolution: expected less than --dt-max minus {STABILITY_DT0_MS} ms "
                f"({a.dt_max - STABILITY_DT0_MS:g} ms), got {a.resolution:g}")


def run(a) -> None:
    from .. import experiments as ex
    with make_sweep(a) as sweep:
        df = ex.timestep_stability(a.character, engines_arg(a.engines), seconds=a.seconds,
                                   resolution=a.resolution * 1e-3, dt0=STABILITY_DT0_MS * 1e-3,
                                   dt_max=a.dt_max * 1e-3, sweep=sweep, pd_mode=a.pd)
        save_runs(sweep, a)
    show(df, a)
