"""Writes the robustness map and the engine-knob sensitivity of the normal walk on every engine into the
'robustness-sensitivity' section of docs/results.md (the generator of that section), with figures in --out.

    .venv/bin/python examples/beyond_study.py            # the full size (locotest.report.beyond.SIZES["full"])
    .venv/bin/python examples/beyond_study.py --quick    # the quick size, as `locotest report --quick`
    .venv/bin/python examples/beyond_study.py --workers 4              # on a Dask LocalCluster
    .venv/bin/python examples/beyond_study.py --scheduler tcp://host:8786   # on a running cluster
"""
import argparse
import sys

import locotest
from locotest.report import beyond
from locotest.experiments import Sweep


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--engines", default=None, help="comma-separated (default: every engine built)")
    p.add_argument("--character", default="instant")
    p.add_argument("--out", default="out/beyond")
    p.add_argument("--results", default="docs/results.md")
    p.add_argument("--no-cache", action="store_true")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", default=None)
    g.add_argument("--workers", type=int, default=None)
    a = p.parse_args(argv)
    engines = a.engines.split(",") if a.engines else locotest.engines()
    size = "quick" if a.quick else "full"
    with Sweep(cache_dir=None if a.no_cache else "default", scheduler=a.scheduler, workers=a.workers) as sweep:
        section = beyond.build_section(a.out, size, a.character, engines, sweep)
    command = "python examples/beyond_study.py" + (" --quick" if a.quick else "")
    path = beyond.write_results(section, size, a.results, command)
    print("\n".join(section["lines"]))
    print(f"{size} size in {section['seconds']:.0f} s; results: {path} (section '{beyond.SECTION}'); figures: {a.out}")


if __name__ == "__main__":
    sys.exit(main())
