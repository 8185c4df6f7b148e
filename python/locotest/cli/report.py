"""``locotest report``: the study's tables, the experiments beyond it and the figures, into a folder."""
from __future__ import annotations

from pathlib import Path

from .args import output_folder
from .common import add_sweep_arguments, engines_arg, make_sweep, save_runs

HELP = "all four tables as Markdown, with figures, into a folder"


def add_arguments(r) -> None:
    add_sweep_arguments(r)
    r.add_argument("--out", type=output_folder, default="report", help="folder for the report")
    r.add_argument("--quick", action="store_true", help="short runs: the whole report in a few minutes")
    r.add_argument("--results", default="docs/results.md", metavar="FILE",
                   help="also write the tables into the 'report' section of this results file, when its folder "
                   "exists (default docs/results.md; '' for none)")


def run(a) -> None:
    from ..report import build_report
    results = Path(a.results) if a.results else None
    if results is not None and not results.parent.is_dir():
        print(f"no folder {results.parent}: the results file is not written")
        results = None
    with make_sweep(a) as sweep:
        path = build_report(a.out, quick=a.quick, character=a.character, engines=engines_arg(a.engines),
                            processes=a.processes, cache=None if a.no_cache else "default", results=results,
                            sweep=sweep)
        save_runs(sweep, a)
    print(f"report: {path}")
    if results is not None:
        print(f"results: {results} (sections 'report' and 'robustness-sensitivity')")
