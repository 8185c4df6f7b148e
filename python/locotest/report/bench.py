"""The text of ``locotest bench`` (:mod:`locotest.bench`): a run's tables as Markdown and its section of a
results file (``bench``, Table 8; ``bench-crowd``, large crowds)."""
from __future__ import annotations

from ..bench import host_text
from ..data import original
from ..results import stamp, write_section


def to_markdown(result: dict) -> str:
    """The run as Markdown tables: cost per step, instructions, memory, soak."""
    lines = ["| engine | characters | threads | µs/step | bare µs/step | ours / bare | µs/character | n / (n × one) "
             "| thread speed-up | host, plain processes | steps/s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['engine']} | {r['characters']} | {r['threads']} | {r['us_per_step']:.1f} | "
                     f"{r['bare_us_per_step']:.1f} | {r['over_bare']:.3f} | {r['us_per_character']:.1f} | "
                     f"{r['scaling']:.3f} | {r['thread_speedup']:.2f} | {host_text(r)} | "
                     f"{r['steps_per_second']:.0f} |")
    if result.get("python_share"):
        lines += ["", "| engine written in Python | µs/step | in its methods µs/step | bare library loop µs/step "
                  "| ours / bare loop | share in Python | same motion |", "|---|---|---|---|---|---|---|"]
        for r in result["python_share"]:
            lines.append(f"| {r['engine']} | {r['us_per_step']:.1f} | {r['interface_us_per_step']:.1f} | "
                         f"{r['bare_loop_us_per_step']:.1f} | {r['over_bare_loop']:.2f} | {r['python_share']:.1%} | "
                         f"{'yes' if r['same_motion'] else 'NO'} |")
    if result.get("callgrind"):
        lines += ["", "| engine | instructions/step | engine | controller | rest |", "|---|---|---|---|---|"]
        for e, cg in result["callgrind"].items():
            if cg:
                lines.append(f"| {e} | {cg['total']:,.0f} | {cg['engine']:,.0f} | {cg['controller']:,.0f} | "
                             f"{cg['rest']:,.0f} |")
    if result.get("memory"):
        lines += ["", "| engine | resident bytes/character | allocated bytes/character | virtual bytes/character "
                  "| shared world: allocated bytes/character |", "|---|---|---|---|---|"]
        for e, m in result["memory"].items():
            lines.append(f"| {e} | {m['rss_per_character']:,.0f} | {m.get('heap_per_character', float('nan')):,.0f} | "
                         f"{m.get('virtual_per_character', float('nan')):,.0f} | "
                         f"{m.get('shared_heap_per_character', float('nan')):,.0f} |")
    if result.get("soak"):
        lines += ["", "| engine | wall s | physics steps | RSS start (B) | RSS end (B) | heap start (B) | heap end (B) |",
                  "|---|---|---|---|---|---|---|"]
        for r in result["soak"]:
            lines.append(f"| {r['engine']} | {r['wall_seconds']:.0f} | {r['steps']:,} | {r['rss_start']:,} | "
                         f"{r['rss_end']:,} | {r['heap_start'] or 0:,} | {r['heap_end'] or 0:,} |")
    return "\n".join(lines) + "\n"


def command_line(result: dict) -> str:
    """The ``locotest bench`` command that makes a run like this one (from the stored run's fields)."""
    rows = result["rows"]
    counts = sorted({r["characters"] for r in rows})
    threads = sorted({r["threads"] for r in rows})
    engines = sorted({r["engine"] for r in rows})
    parts = ["locotest bench"]
    if engines != sorted(result.get("build", {}).get("engines", engines)):
        parts.append("--engines " + ",".join(engines))
    if counts != [1, 10, 100]:
        parts.append("--characters " + ",".join(map(str, counts)))
    cores = result.get("cores")
    if threads != sorted({1, cores}):
        parts.append("--threads " + ",".join(map(str, threads)))
    if result.get("steps", 2000) != 2000:
        parts.append(f"--steps {result['steps']}")
    if result.get("repeats", 15) != 15:
        parts.append(f"--repeats {result['repeats']}")
    if any(r["engine"] == "mujoco-python" for r in rows):
        parts.append("--with-registered")
    if result.get("python_share"):
        parts.append("--python-share")
    if result.get("callgrind"):
        parts.append("--callgrind")
    if result.get("memory"):
        parts.append("--memory")
    if result.get("soak"):
        parts.append(f"--soak {result['soak'][0]['wall_seconds']:.0f}")
    return " ".join(parts)


SECTION_TITLES = {"bench": "Cost per step (Table 8, `locotest bench`)",
                  "bench-crowd": "Cost per step in large crowds (`locotest bench`)"}


def results_section(result: dict, source: str | None = None, section: str = "bench") -> str:
    """The run as a ``bench`` section of docs/results.md: what ran, on which build and machine, the tables."""
    mach = dict(result.get("machine") or {})
    mach.setdefault("cores", result.get("cores"))
    flags = (f" --section {section}" if section != "bench" else "") + (f" --from {source}" if source else "")
    lines = [f"## {SECTION_TITLES[section]}", "",
             f"Written by `locotest bench --markdown{flags}`, from one run of "
             f"`{command_line(result)}`: {result.get('character', 'bipv3')} normal walk, every character in an "
             "engine world of its own. \"bare\" is the same engine stepping the same walk with the controllers' "
             "torques replayed from a buffer (same final state hash), so `ours / bare` is the cost of the "
             "controller; `n / (n × one)` is the per-character CPU time against that of one character stepped "
             "over the same steps of the walk in the same round (the process's CPU time, all threads: on a shared "
             "machine a long slice and a short one get different shares of a core); the speed-up is one thread "
             "against several, beside what the host gave "
             "as many plain processes, each stepping one character, just before and after the engine's rounds (on "
             "a shared machine a thread speed-up means something only beside it)."
             + (" The one-character rows are the crowds' references." if section == "bench-crowd" else "")
             + (" For the engines written in Python (`--python-share`, one character, one thread): the time spent "
                "inside the engine's methods, and the *bare library loop*, the library stepped again over the same "
                "steps with the recorded forces alone (pydrake's discrete update, MuJoCo's `mj_step`; it ends in the "
                "same state); the share in Python is (in its methods − bare loop) / µs per step."
                if result.get("python_share") else ""),
             "",
             stamp(result.get("build", {}), mach), "", to_markdown(result).rstrip(), "",
             original_cost_note()]
    return "\n".join(lines)


def original_cost_note() -> str:
    """The original's and the study's cost per step, in a sentence (data/original.json)."""
    o = original()
    us, per = o["cost"]["us_per_step"], o["cost"]["us_per_character"]["ode"]
    ins = o["cost"]["instructions_per_step"]
    return (f"The original on ODE 0.9: {us['ode']} µs per step for one BipV3 with dWorldStep, {us['ode-quick']} µs "
            f"with dWorldQuickStep, {per['10']} and {per['100']} µs per character with 10 and 100; "
            f"{ins['ode']:,} instructions per step on `ode` ({ins['ode-quick']:,} on `ode-quick`, "
            f"{ins['controller']:,} in its controller), relinked on ODE 0.16. The LocoTest study: "
            f"{o['study']['us_per_step_one_character']['ode']:.0f} µs for one character on ODE, "
            f"{'a' if o['study']['threads_gain'] else 'no'} gain from threads.")


def write_results(result: dict, path, source: str | None = None, section: str = "bench"):
    """The run's section written into the results file at ``path``."""
    return write_section(section, results_section(result, source, section), path)
