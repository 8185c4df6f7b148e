"""``locotest bench``: the cost per step of engines x characters x threads, against the bare engine
(:mod:`locotest.bench` measures, :mod:`locotest.report.bench` writes the tables)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .args import character_name, engine_list, float_in, input_file, int_in, int_list, output_file
from .common import MAX_SECONDS

HELP = "cost per step: engines x characters x threads, against the bare engine"


def add_arguments(b) -> None:
    b.add_argument("--engines", type=_engines_arg, default="all")
    b.add_argument("--with-registered", dest="with_registered", action="store_true",
                   help="also load the example plugin (ode-plugin) and register mujoco-python (from "
                   "examples/python_engine/mujoco_python.py, run from the repository root)")
    b.add_argument("--python-share", dest="python_share", action="store_true",
                   help="for each engine written in Python with a bare library loop (drake, mujoco-python): the "
                   "share of its step spent in Python and ours / bare against the library's own loop")
    b.add_argument("--pd-modes", dest="pd_modes", action="store_true",
                   help="also the cost per simulated second of each PD mode and time step (docs/controller.md#pd-modes)")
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
    b.add_argument("--section", choices=("bench", "bench-crowd"), default="bench",
                   help="the results file's section to write: 'bench' (Table 8) or 'bench-crowd' (a run of large "
                   "crowds, e.g. --characters 1,1000)")
    b.add_argument("--from", dest="from_json", type=input_file, default=None, metavar="FILE",
                   help="measure nothing: render the tables of a stored run (its JSON) into --markdown")
    b.add_argument("--callgrind", action="store_true", help="also count instructions per step with valgrind")
    b.add_argument("--memory", action="store_true", help="also measure resident memory per character")
    b.add_argument("--soak", type=float_in(0, MAX_SECONDS), default=0.0,
                   help="also step one character this many wall seconds and "
                   "report RSS at start and end (e.g. 600)")


REGISTERED_LATER = ("ode-plugin", "mujoco-python")  # what --with-registered registers (cli/terrain.py)


def _engines_arg(s: str) -> list[str]:
    """engine_list, but the engines --with-registered registers pass through to check(), which knows them."""
    from argparse import ArgumentTypeError
    try:
        return engine_list(s)
    except ArgumentTypeError:
        import locotest
        names = [e.strip() for e in s.split(",") if e.strip()]
        if names and all(e in locotest.engines() or e in REGISTERED_LATER for e in names):
            return names
        raise


def check(p, a) -> None:
    # the engines --with-registered registers are known only once it has registered them
    import locotest
    if getattr(a, "with_registered", False):
        from .terrain import registered_sources
        registered_sources()
    unknown = [e for e in a.engines if e not in locotest.engines()]
    if unknown:
        p.error(f"argument --engines: {', '.join(unknown)} need --with-registered (registered: "
                f"{', '.join(locotest.engines())})")


def run(a) -> dict:
    """Measures as the options say (or reads --from), prints the rows, writes --json and --markdown."""
    from .. import _core, bench, build_info
    from .. import engines as available_engines
    from ..report.bench import write_results
    from ..results import machine

    if getattr(a, "from_json", None):
        result = json.loads(Path(a.from_json).read_text())
        section = getattr(a, "section", "bench")
        path = write_results(result, a.markdown or "docs/results.md", source=a.from_json, section=section)
        print(f"tables of {a.from_json}: {path} (section '{section}')")
        return result
    # the command line hands lists (args.engine_list, int_list); a script may hand the strings
    def split(v):
        return v.split(",") if isinstance(v, str) else list(v)
    engines = available_engines() if a.engines in ("all", "", None) else split(a.engines)
    counts = [int(x) for x in split(a.characters)]
    cores = os.cpu_count() or 1
    thread_counts = sorted({cores if t == "all" else int(t) for t in split(a.threads)})
    if not counts or min(counts) < 1 or not thread_counts or min(thread_counts) < 1 or a.repeats < 1 or a.steps < 1:
        raise ValueError(f"bench: character counts, thread counts, steps and repeats must each be >= 1; got "
                         f"characters={counts}, threads={thread_counts}, steps={a.steps}, repeats={a.repeats}")
    print(f"build: {build_info()}")
    print(f"machine: {cores} cores; every row below comes from this one run")
    rows = []
    for e in engines:
        k = max(thread_counts)
        # what the host gives k plain processes, just before and just after this engine's rounds
        host = [bench.host_speedup(e, a.character, k=k)] if k > 1 else []
        measured = bench.measure_engine(e, a.character, counts, thread_counts, a.steps, a.repeats)
        host += [bench.host_speedup(e, a.character, k=k)] if k > 1 else []
        for r in measured:
            r["host_speedup"] = float(np.mean(host)) if host and r["threads"] > 1 else float("nan")
            r["host_speedups"] = host if r["threads"] > 1 else []
        rows += measured
    print(f"{'engine':<10} {'chars':>5} {'thr':>3} {'us/step':>9} {'bare us':>9} {'ours/bare':>9} "
          f"{'us/char':>8} {'n/(n x 1)':>9} {'speed-up':>8} {'host':>5} {'steps/s':>8} same")
    for r in rows:
        print(f"{r['engine']:<10} {r['characters']:>5} {r['threads']:>3} {r['us_per_step']:>9.1f} "
              f"{r['bare_us_per_step']:>9.1f} {r['over_bare']:>9.3f} {r['us_per_character']:>8.1f} "
              f"{r['scaling']:>9.3f} {r['thread_speedup']:>8.2f} {bench.host_text(r):>5} {r['steps_per_second']:>8.0f} "
              f"{'–' if r['same_motion'] is None else 'yes' if r['same_motion'] else 'NO'}")
    if any(r["threads"] > 1 for r in rows):
        print(f"host: what the machine gave {max(thread_counts)} plain processes stepping one character each, "
              "just before and after the engine's rounds (a thread speed-up is read against it)")
    result = dict(build=build_info(), cores=cores, machine=machine(), character=a.character, steps=a.steps,
                  repeats=a.repeats, rows=rows)
    if "ode-quick" in engines:
        result["ode_quickstep_rng"] = _core.engine_info("ode-quick")["details"]["quickstep_rng"]
        print(f"ode-quick quickstep RNG: {result['ode_quickstep_rng']}")
    if getattr(a, "pd_modes", False):
        result["pd_cost"] = []
        print(f"\n{'engine':<18} {'pd':<8} {'dt ms':>6} {'us/step':>9} {'s per sim s':>11} {'/ explicit 0.5':>14} "
              f"{'real-time chars':>15} walked")
        for e in engines:
            for r in bench.pd_cost(e, "instant", repeats=min(a.repeats, 3)):
                result["pd_cost"].append(r)
                print(f"{e:<18} {r['pd']:<8} {r['dt'] * 1e3:>6.2f} {r['us_per_step']:>9.1f} "
                      f"{r['wall_per_simulated_second']:>11.4f} {r['over_explicit']:>14.3f} "
                      f"{r['realtime_characters']:>15.1f} {'yes' if r['walked'] else 'no'}")
    if getattr(a, "python_share", False):
        result["python_share"] = []
        print(f"\n{'engine':<14} {'us/step':>9} {'in engine':>10} {'bare loop':>10} {'ours/bare loop':>14} "
              f"{'Python share':>12} same")
        for e in engines:
            r = bench.python_share(e, a.character, steps=max(100, a.steps // 4), repeats=a.repeats)
            if r is None:
                continue
            result["python_share"].append(r)
            print(f"{e:<14} {r['us_per_step']:>9.1f} {r['interface_us_per_step']:>10.1f} "
                  f"{r['bare_loop_us_per_step']:>10.1f} {r['over_bare_loop']:>14.2f} {r['python_share']:>12.1%} "
                  f"{'yes' if r['same_motion'] else 'NO'}")
    if getattr(a, "callgrind", False):
        result["callgrind"] = {}
        print(f"\n{'engine':<10} {'instr/step':>11} {'engine':>10} {'controller':>11} {'rest':>9}")
        for e in engines:
            cg = bench.callgrind(e, a.character)
            result["callgrind"][e] = cg
            if cg:
                print(f"{e:<10} {cg['total']:>11,.0f} {cg['engine']:>10,.0f} {cg['controller']:>11,.0f} {cg['rest']:>9,.0f}")
    if getattr(a, "memory", False):
        result["memory"] = {}
        print(f"\n{'engine':<10} {'heap bytes/character':>21} {'RSS bytes/character':>20} {'virtual bytes/char':>19} "
              f"{'shared world heap/char':>23}")
        for e in engines:
            m = bench.memory_per_character(e, a.character)
            result["memory"][e] = m
            print(f"{e:<10} {m.get('heap_per_character', float('nan')):>21,.0f} {m['rss_per_character']:>20,.0f} "
                  f"{m.get('virtual_per_character', float('nan')):>19,.0f} "
                  f"{m.get('shared_heap_per_character', float('nan')):>23,.0f}")
    if getattr(a, "soak", 0):
        result["soak"] = []
        print(f"\n{'engine':<10} {'wall s':>7} {'steps':>9} {'RSS start MB':>13} {'RSS end MB':>11} "
              f"{'heap start B':>13} {'heap end B':>11}")
        for e in engines:
            r = bench.soak(e, a.character, a.soak)
            result["soak"].append(r)
            print(f"{e:<10} {r['wall_seconds']:>7.0f} {r['steps']:>9} {r['rss_start'] / 2**20:>13.1f} "
                  f"{r['rss_end'] / 2**20:>11.1f} {r['heap_start'] or 0:>13,} {r['heap_end'] or 0:>11,}")
    if getattr(a, "markdown", None):
        section = getattr(a, "section", "bench")
        print(f"tables: {write_results(result, a.markdown, section=section)} (section '{section}')")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(result, indent=1, default=float))
        print(f"\nresults: {a.json}")
    return result
