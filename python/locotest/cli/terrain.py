"""``locotest terrain``: the normal walk on slopes up and down and on stairs, per engine."""
from __future__ import annotations

from pathlib import Path

from .args import add_cluster_arguments, float_in, int_in, output_file
from .common import MAX_SECONDS, make_sweep

HELP = "the normal walk on slopes up and down and on stairs, per engine"
# the engine written in Python that --with-registered registers, an example of the repository (not installed)
PYTHON_ENGINE = Path("examples") / "python_engine" / "mujoco_python.py"


def registered_sources() -> dict[str, dict]:
    """The engines --with-registered adds, registered here, and where each comes from (every worker of the
    sweep registers them from there): the example C++ plugin built with the package (ode-plugin) and, from
    the repository root, the example engine in Python (mujoco-python), each where it is available."""
    import hashlib

    from ..experiments.jobs import load_engine_source
    from ..registry import example_plugin_path

    sources = {}
    if example_plugin_path() is not None:
        sources["ode-plugin"] = dict(plugin=str(example_plugin_path()))
    if PYTHON_ENGINE.is_file():
        # the file's hash keys the result cache: a change of the example engine reruns its walks
        sources["mujoco-python"] = dict(python=str(PYTHON_ENGINE.resolve()), register="register_mujoco_python",
                                        sha256=hashlib.sha256(PYTHON_ENGINE.read_bytes()).hexdigest())
    for name, source in list(sources.items()):
        try:
            load_engine_source(name, source)
        except ImportError:
            del sources[name]  # its engine's package is not installed
    return sources


def add_arguments(t) -> None:
    t.add_argument("--engines", default="all", help="comma-separated engine names (default: every registered one)")
    t.add_argument("--with-registered", dest="with_registered", action="store_true",
                   help="also load the example plugin (ode-plugin) and register mujoco-python (from "
                   f"{PYTHON_ENGINE}, run from the repository root)")
    t.add_argument("--quick", action="store_true",
                   help="the quick report's size: four slopes, the flat ground, the stairs twice and the other "
                   "terrains, 10 s walks")
    t.add_argument("--adaptations", default=None, metavar="LIST",
                   help="comma-separated terrain adaptations, a column each (off, swing, full; default all)")
    t.add_argument("--limits", action="store_true",
                   help="instead: the largest slope up and down and stair rise the walk crosses in 20 s (or "
                   "--seconds), per engine and adaptation, by bisection; --markdown writes the 'terrain-limits' "
                   "section")
    t.add_argument("--bisections", type=int_in(0, 10), default=2, help="halvings after the first failure (--limits)")
    t.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=None, help="length of each walk (default 20, quick 10)")
    t.add_argument("--processes", type=int_in(1, 1024), default=None, help="worker processes (default: every core)")
    t.add_argument("--no-cache", dest="no_cache", action="store_true")
    add_cluster_arguments(t)
    t.add_argument("--markdown", nargs="?", type=output_file, const="docs/results.md", default=None, metavar="FILE",
                   help="write the 'terrain' section of this results file (default docs/results.md)")
    t.add_argument("--figure", type=output_file, default=None, metavar="PNG", help="save the figure here")


def _engines(a) -> list[str]:
    import locotest
    if a.engines in ("all", ""):
        return locotest.engines()
    return [e.strip() for e in a.engines.split(",") if e.strip()]


def check(p, a) -> None:
    # the engine names are known only once --with-registered has registered its engines: checked here, before
    # any walk, rather than by the argument's type
    import locotest
    a.sources = registered_sources() if a.with_registered else {}
    engines = _engines(a)
    from ..world import TERRAIN_ADAPTATIONS
    if a.adaptations is not None:
        names = [x.strip() for x in a.adaptations.split(",") if x.strip()]
        bad = [x for x in names if x not in TERRAIN_ADAPTATIONS]
        if bad or not names:
            p.error(f"argument --adaptations: unknown adaptation(s) {', '.join(bad) or repr(a.adaptations)}; "
                    f"expected a comma-separated list of {', '.join(TERRAIN_ADAPTATIONS)}")
        a.adaptation_list = tuple(names)
    else:
        a.adaptation_list = None
    unknown = [e for e in engines if e not in locotest.engines()]
    if unknown or not engines:
        hint = "" if a.with_registered else " (ode-plugin and mujoco-python need --with-registered)"
        p.error(f"argument --engines: unknown engine(s) {', '.join(unknown) or repr(a.engines)}; available: "
                f"{', '.join(locotest.engines())} or all{hint}")


def run(a) -> None:
    from ..experiments import terrain as tx
    from ..report import terrain as text
    from ..results import write_section

    sources = getattr(a, "sources", None)
    if sources is None:
        sources = registered_sources() if a.with_registered else {}
    engines = _engines(a)
    adaptations = getattr(a, "adaptation_list", None)
    flags = (" --with-registered" if a.with_registered else "") + (" --quick" if a.quick else "") + \
            (f" --seconds {a.seconds:g}" if a.seconds is not None else "") + \
            (f" --adaptations {','.join(adaptations)}" if adaptations else "")
    if a.limits:
        seconds = a.seconds if a.seconds is not None else 20.0
        with make_sweep(a) as sweep:
            df = tx.terrain_limits(engines, adaptations=adaptations or tx.ADAPTATIONS, seconds=seconds,
                                   bisections=a.bisections, sweep=sweep, engine_sources=sources)
        print(text.limits_markdown(df))
        if a.markdown:
            cmd = "locotest terrain --limits" + flags + (f" --bisections {a.bisections}" if a.bisections != 2 else "") \
                + " --markdown"
            write_section(text.LIMITS_SECTION, text.limits_section(df, cmd, seconds, a.bisections), a.markdown)
            print(f"results: {a.markdown} (section '{text.LIMITS_SECTION}')")
        return
    size = dict(tx.QUICK if a.quick else tx.FULL)
    if a.seconds is not None:
        size["seconds"] = a.seconds
    if adaptations:
        size["adaptations"] = adaptations
    with make_sweep(a) as sweep:
        df = tx.terrain_outcomes(engines, sweep=sweep, engine_sources=sources, **size)
    print(text.markdown(df))
    print()
    print(text.summary(df))
    if a.figure:
        from .. import plotting
        plotting.save(tx.terrain_figure(df), a.figure)
    if a.markdown:
        cmd = "locotest terrain" + flags + " --markdown"
        write_section("terrain", text.section(df, cmd, size["seconds"]), a.markdown)
        print(f"results: {a.markdown} (section 'terrain')")
