"""The performance issues' targets, checked against one ``locotest bench`` run (its JSON).

A target is not a measurement: the library measures (``locotest bench --json FILE``), this script reads the
run and says which target it meets::

    .venv/bin/python benchmarks/targets.py benchmarks/results/latest.json
    .venv/bin/python benchmarks/targets.py RUN.json --section bench-crowd   # the crowds' targets only
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from locotest.bench import host_text


def _original_cost() -> dict:
    # the original implementation's cost per step (data/original.json): wall time and instructions
    from locotest.data import original
    return original()["cost"]


def targets(result: dict) -> list[dict]:
    """The performance issue's targets, each with what this run measured."""
    out = []

    def add(target, measured, met, fmt="{:.3f}"):
        out.append(dict(target=target, measured=fmt.format(measured), value=float(measured), met=bool(met)))

    cost = _original_cost()
    rows = result["rows"]
    by = {(r["engine"], r["characters"], r["threads"]): r for r in rows}
    cg = result.get("callgrind") or {}
    if cg:
        worst = max(v["controller"] for v in cg.values() if v)
        # the target: a quarter of the original's controller, rounded to 32,000
        add("controller instructions/step <= 0.25 x original (32,000)", worst, worst <= 32_000, "{:,.0f}")
    for e, limit in (("ode", 600_000), ("ode-quick", 0.9 * cost["instructions_per_step"]["ode-quick"])):
        if cg.get(e):
            add(f"{e}: instructions/step <= {limit:,.0f}", cg[e]["total"], cg[e]["total"] <= limit, "{:,.0f}")
    for e in ("ode",):
        us = cost["us_per_step"][e]
        r = by.get((e, 1, 1))
        if r:
            add(f"{e}: 1 character, us/step <= 0.85 x original's {us} us", r["us_per_step"],
                r["us_per_step"] <= 0.85 * us, "{:.1f}")
    for r in rows:
        if r["characters"] == 1 and r["threads"] == 1:
            add(f"{r['engine']}: ours / bare engine <= 1.10 (1 character)", r["over_bare"], r["over_bare"] <= 1.10)
    counts = sorted({r["characters"] for r in rows})
    top = max([c for c in counts if c < 1000], default=1)
    if top > 1:
        for r in rows:
            if r["characters"] == top and r["threads"] == 1:
                add(f"{r['engine']}: {top} characters / ({top} x one) <= 1.05", r["scaling"], r["scaling"] <= 1.05)
    for r in rows:
        # a crowd of 1,000 and more in one World step: the per-character cost within 1.10 x one character's
        if r["characters"] >= 1000 and r["threads"] == 1:
            add(f"{r['engine']}: {r['characters']} characters / ({r['characters']} x one) <= 1.10", r["scaling"],
                r["scaling"] <= 1.10)
    mem = result.get("memory") or {}
    for e, m in mem.items():
        worst = max(m.get("heap_per_character", 0.0), m.get("virtual_per_character", 0.0), m["rss_per_character"])
        add(f"{e}: bytes per character <= 1 MB (heap, VM, RSS)", worst / 1e6, worst <= 1e6, "{:.3f} MB")
        if "shared_heap_per_character" in m:
            # allocated bytes only: measured after the worlds of their own are freed, resident size reuses pages
            shared = m["shared_heap_per_character"]
            add(f"{e}: bytes per character in a shared world <= 1 MB (allocated)", shared / 1e6, shared <= 1e6,
                "{:.3f} MB")
    if top > 1:
        for r in rows:
            if r["characters"] == top and r["threads"] > 1:
                host = "" if host_text(r) == "–" else f" (host: {host_text(r)})"
                add(f"{r['engine']}: {top} characters, {r['threads']} threads speed-up >= 1.8", r["thread_speedup"],
                    r["thread_speedup"] >= 1.8, "{:.2f}" + host)
    return out


def crowd_target(t: dict) -> bool:
    # "ENGINE: N characters / (N x one) <= 1.10" with N of 1,000 and more
    m = re.match(r"\S+: (\d+) characters / ", t["target"])
    return bool(m) and int(m.group(1)) >= 1000


def markdown(result: dict, section: str = "bench") -> str:
    """The targets as a Markdown table. For ``bench-crowd`` only the crowds' targets: the one-character rows there
    are the crowds' references, and the one-character targets are Table 8's."""
    shown = [t for t in targets(result) if section != "bench-crowd" or crowd_target(t)]
    lines = ["| target | measured | met |", "|---|---|---|"]
    lines += [f"| {t['target']} | {t['measured']} | {'yes' if t['met'] else '**no**'} |" for t in shown]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="the performance issues' targets against a stored bench run")
    p.add_argument("run", help="a bench run's JSON (locotest bench --json FILE)")
    p.add_argument("--section", choices=("bench", "bench-crowd"), default="bench")
    a = p.parse_args(argv)
    path = Path(a.run)
    if not path.is_file():
        p.error(f"no file {a.run!r}")
    print(markdown(json.loads(path.read_text()), a.section), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
