"""How long the test suite takes, per tier and as `make test` / `make test-all`, optionally beside busy processes.

A benchmark, not a test: it runs the suite's own commands, reads pytest's closing line and writes what it
measured into the `test-suite` section of docs/results.md (stamped with the build and the machine) and the
tier table of the README's Tests section (between its `locotest:begin test-suite` markers).

    .venv/bin/python benchmarks/suite_time.py                      # every tier alone, then make test and test-all
    .venv/bin/python benchmarks/suite_time.py --targets test --repeat 3 --load 2 --no-tiers  # make test 3 times,
                                                                   # two `while True: pass` processes beside it
    .venv/bin/python benchmarks/suite_time.py --fresh --targets test --no-tiers  # make test in a fresh clone,
                                                                   # the bootstrap (venv, wheels, build) included
"""
from __future__ import annotations

import argparse
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TIERS  # noqa: E402  (the tier folders and what each protects)

# the budgets of the test-tiers issue, on a 2-core machine
BUDGET_SECONDS = {"test": 8 * 60, "test-all": 20 * 60, "fresh test": 15 * 60}
SUMMARY = re.compile(r"^=*\s*(?P<counts>(?:\d+ \w+(?:, )?)+) in [\d.]+s", re.M)


def counts_of(output: str) -> str:
    """pytest's closing counts ('2436 passed, 4 skipped'), or what ended the run when there are none."""
    found = SUMMARY.findall(output)
    if found:
        return found[-1].strip()
    tail = [line for line in output.strip().splitlines() if line.strip()]
    return "no pytest summary: " + (tail[-1][:120] if tail else "no output")


def run(command: list[str], cwd: Path) -> tuple[float, int, str]:
    t0 = time.perf_counter()
    p = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    return time.perf_counter() - t0, p.returncode, counts_of(p.stdout + p.stderr)


def busy(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def fresh_clone() -> Path:
    where = Path(tempfile.mkdtemp(prefix="locotest-fresh-")) / "locotest"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(where)], check=True)
    return where


def cold_study_cache(where: Path) -> None:
    """Empties the study tier's walk cache, so that a timed run walks every walk (tests/study/conftest.py)."""
    shutil.rmtree(where / "tests" / "study" / ".cache", ignore_errors=True)


def measure(targets: list[str], tiers: bool, repeat: int, load: int, fresh: bool) -> list[dict]:
    rows = []
    procs = busy(load)
    try:
        if tiers:
            for tier in TIERS:
                cmd = [str(ROOT / ".venv" / "bin" / "python"), "-m", "pytest", "-q", "-n", "auto", "-m", "",
                       "-p", "no:cacheprovider", f"tests/{tier}"]
                cold_study_cache(ROOT)
                wall, rc, counts = run(cmd, ROOT)
                rows.append(dict(what=f"tests/{tier}", wall=wall, rc=rc, counts=counts, load=load))
                print(f"tests/{tier}: {wall:.0f} s, {counts}", flush=True)
        for target in targets:
            for k in range(repeat):
                where = fresh_clone() if fresh else ROOT
                cold_study_cache(where)
                wall, rc, counts = run(["make", target], where)
                name = f"{'fresh ' if fresh else ''}{target}"
                rows.append(dict(what=f"make {target}" + (" (fresh clone, bootstrap included)" if fresh else ""),
                                 budget=BUDGET_SECONDS.get(name), wall=wall, rc=rc, counts=counts, load=load))
                print(f"make {target}{' (fresh)' if fresh else ''} #{k + 1}: {wall:.0f} s, exit {rc}, {counts}",
                      flush=True)
    finally:
        for p in procs:
            p.kill()
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| what | busy processes beside it | wall time | budget | exit | pytest's count |", "|---|---|---|---|---|---|"]
    for r in rows:
        budget = f"{r['budget'] / 60:.0f} min" if r.get("budget") else "–"
        lines.append(f"| {r['what']} | {r['load']} | {r['wall'] / 60:.1f} min | {budget} | {r['rc']} | {r['counts']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--targets", default="test,test-all", help="make targets to time, comma-separated")
    p.add_argument("--no-tiers", dest="tiers", action="store_false", help="do not time each tier folder alone")
    p.add_argument("--repeat", type=int, default=1, help="runs of each target")
    p.add_argument("--load", type=int, default=0, help="busy processes (while True: pass) beside the runs")
    p.add_argument("--fresh", action="store_true", help="run each target in a fresh clone of this checkout")
    p.add_argument("--results", default=str(ROOT / "docs" / "results.md"), help="results file ('' for none)")
    p.add_argument("--readme", default=str(ROOT / "README.md"), help="README with the tier table ('' for none)")
    p.add_argument("--section", default="test-suite", help="results section to write")
    a = p.parse_args(argv)
    if a.repeat < 1 or a.load < 0:
        p.error("--repeat must be >= 1 and --load >= 0")
    targets = [t for t in a.targets.split(",") if t]
    rows = measure(targets, a.tiers, a.repeat, a.load, a.fresh)
    from locotest import build_info
    from locotest.results import machine, stamp, write_section

    command = "python benchmarks/suite_time.py " + shlex.join(argv if argv is not None else sys.argv[1:])
    body = [f"## The test suite's time{' beside busy processes' if a.load else ''}", "",
            stamp(build_info(), machine()), "", f"Written by `{command.strip()}`.", "",
            "Each tier is its folder of `tests/` run alone (`pytest -n auto -m \"\" tests/<tier>`); `make test` runs "
            "every tier but study, `make test-all` every one, both with pytest-xdist on every core; the study tier's "
            "walk cache is emptied before each run.", "", table(rows)]
    if a.results:
        write_section(a.section, "\n".join(body), a.results)
    if a.readme and a.tiers and not a.load and not a.fresh:
        write_section("test-suite", table(rows), a.readme)
    return 0 if all(r["rc"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
