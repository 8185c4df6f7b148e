"""``locotest sensitivity``: each engine's knobs, one at a time and by Sobol indices (SALib)."""
from __future__ import annotations

from .args import float_in, int_in, output_folder, power_of_two, style_name
from .common import MAX_SECONDS, add_sweep_arguments, analysis_out, engines_arg, make_sweep, save_runs, table

HELP = "engine-knob sensitivity: one at a time and Sobol (SALib), per engine"


def add_arguments(p) -> None:
    add_sweep_arguments(p)
    p.add_argument("--style", type=style_name, default="normal")
    p.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=8.0, help="length of each walk (s)")
    p.add_argument("--n", type=power_of_two(2, 2**20), default=16,
                   help="Sobol base samples, a power of 2 (n (k + 2) walks for k knobs)")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0)
    p.add_argument("--out", type=output_folder, default="out/sensitivity",
                   help="folder for the tornado charts, CSV and runs.parquet ('' for none)")


def check(p, a) -> None:
    from ..experiments.knobs import SPEED_FROM
    if a.seconds < SPEED_FROM + 1.0:
        p.error(f"argument --seconds: expected at least {SPEED_FROM + 1.0:g} s (the reached speed is read from "
                f"{SPEED_FROM:g} s on), got {a.seconds:g}")


def run(a) -> None:
    from ..experiments import knobs as kn
    from ..plotting import save
    out = analysis_out(a)
    engines = engines_arg(a.engines)
    with make_sweep(a) as sweep:
        res = kn.sensitivity(a.character, engines, a.style, seconds=a.seconds, n=a.n, seed=a.seed, sweep=sweep)
        save_runs(sweep, a, out)
    ranked_by = res["ranking"].attrs.get("ranked_by", {})
    not_computed = res["ranking"].attrs.get("not_computed", {})
    for e in engines:
        key = ranked_by.get(e, "ST_distance")
        what = {"ST_distance": "the motion distance", "ST_speed": "the reached speed", "ST_fell": "falling"}
        print(f"\n{e}: knobs ranked by the total Sobol index of {what.get(key, key)}")
        print(table(kn.ranking_table(res["ranking"], e)))
        for m, why in not_computed.get(e, {}).items():
            why = why.replace("record longer, or lower first_step= or steps=", "raise --seconds")
            print(f"{m} not computed (–): {why}")
    if getattr(a, "csv", None):
        res["ranking"].to_csv(a.csv, index=False)
    if out is not None:
        for e in engines:
            save(kn.tornado_figure(res["oat"], e), out / f"tornado_{e}.png")
        res["ranking"].to_csv(out / "sensitivity.csv", index=False)
        print(f"figures: {out}/tornado_*.png")
