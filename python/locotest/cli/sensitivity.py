"""``locotest sensitivity``: each engine's knobs, one at a time and by Sobol indices (SALib)."""
from __future__ import annotations

from .args import float_in, int_in, positive_int, style_name
from .common import MAX_SECONDS, add_sweep_arguments, analysis_out, engines_arg, make_sweep, save_runs, table

HELP = "engine-knob sensitivity: one at a time and Sobol (SALib), per engine"


def add_arguments(p) -> None:
    add_sweep_arguments(p)
    p.add_argument("--style", type=style_name, default="normal")
    p.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=8.0, help="length of each walk (s)")
    p.add_argument("--n", type=positive_int, default=16, help="Sobol base samples, a power of 2 (n (k + 2) walks "
                   "for k knobs)")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0)
    p.add_argument("--out", default="out/sensitivity", help="folder for the tornado charts, CSV and runs.parquet "
                   "('' for none)")


def run(a) -> None:
    from ..experiments import knobs as kn
    from ..plotting import save
    out = analysis_out(a)
    engines = engines_arg(a.engines)
    with make_sweep(a) as sweep:
        res = kn.sensitivity(a.character, engines, a.style, seconds=a.seconds, n=a.n, seed=a.seed, sweep=sweep)
        save_runs(sweep, a, out)
    for e in engines:
        print(f"\n{e}: knobs ranked by the total Sobol index of the motion distance")
        print(table(kn.ranking_table(res["ranking"], e)))
    if getattr(a, "csv", None):
        res["ranking"].to_csv(a.csv, index=False)
    if out is not None:
        for e in engines:
            save(kn.tornado_figure(res["oat"], e), out / f"tornado_{e}.png")
        res["ranking"].to_csv(out / "sensitivity.csv", index=False)
        print(f"figures: {out}/tornado_*.png")
