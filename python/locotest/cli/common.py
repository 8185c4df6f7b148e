"""What several commands share: the sweep's options and back end, the table printed (and saved), the walks a
video, view or export command works on."""
from __future__ import annotations

from pathlib import Path

from .args import add_cluster_arguments, character_name, engine_list, float_in, int_in, output_file, style_or_none

# the longest walk a command runs (s): a day of simulated time
MAX_SECONDS = 86400.0


def engines_arg(s):
    # --engines is parsed by engine_list already; a string still comes from callers of run() in Python
    return engine_list(s) if s is None or isinstance(s, str) else s


def add_sweep_arguments(p, engines=True):
    """--character, --engines, --processes, --no-cache, --csv and the sweep's back end (see cluster_arguments)."""
    p.add_argument("--character", type=character_name, default="instant",
                   help="instant (the study's, default), bipv3, or a character file")
    if engines:
        p.add_argument("--engines", type=engine_list, default="all",
                       help="comma-separated engine names (default: every engine built)")
    p.add_argument("--processes", type=int_in(1, 1024), default=None, help="worker processes (default: every core)")
    p.add_argument("--no-cache", action="store_true", help="recompute instead of reading the result cache")
    p.add_argument("--csv", type=output_file, default=None, help="also write the table to this CSV file")
    cluster_arguments(p)


def cluster_arguments(p):
    # the sweep's back end: the local process pool (default), a running Dask scheduler, or a LocalCluster here
    add_cluster_arguments(p)
    p.add_argument("--parquet", type=output_file, default=None, metavar="FILE",
                   help="also write every run of the sweep as one tidy table (Parquet) to this file")


def make_sweep(a):
    """The sweep the options ask for (processes, Dask scheduler or workers, the cache or none): the one
    :func:`locotest.cli.main` connected before the run (``a.sweep``), else a new one."""
    if getattr(a, "sweep", None) is not None:
        return a.sweep
    from ..experiments import Sweep
    return Sweep(cache_dir=None if getattr(a, "no_cache", False) else "default", processes=a.processes,
                 scheduler=getattr(a, "scheduler", None), workers=getattr(a, "workers", None),
                 connect_timeout=getattr(a, "connect_timeout", None))


def connect_scheduler(p, a) -> None:
    """--scheduler: connects now, before any work, and keeps the connection for the run (``a.sweep``); a
    scheduler that does not answer within --connect-timeout is a usage error."""
    if not getattr(a, "scheduler", None):
        return
    try:
        a.sweep = make_sweep(a).connect()
    except ConnectionError as e:
        why = str(e).removeprefix("Sweep: ")
        p.error(f"argument --scheduler: {why}; --connect-timeout waits longer, and without --scheduler the command "
                "runs on local processes")


def save_runs(sweep, a, folder=None):
    """The sweep's tidy table: --parquet FILE, else runs.parquet beside the figures."""
    from ..experiments.tidy import write_parquet
    path = getattr(a, "parquet", None) or (Path(folder) / "runs.parquet" if folder else None)
    if path and sweep.tables:
        print(f"runs: {write_parquet(sweep.tidy(), path)} ({len(sweep.tidy())} runs)")


def table(df, index=False):
    from ..results import markdown_table
    return markdown_table(df, index=index)


def show(df, a, index=False):
    """Prints the table as Markdown and writes it to --csv when given."""
    print(table(df, index=index))
    if getattr(a, "csv", None):
        df.to_csv(a.csv)


def analysis_out(a):
    """The --out folder, made (None for '')."""
    out = Path(a.out) if a.out else None
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"--out: cannot make the folder {str(out)!r}: {e.strerror or e}") from None
    return out


def recording_arguments(p, engines_default="ode"):
    """Recordings given as files, or the fresh walks to make instead."""
    p.add_argument("recordings", nargs="*", metavar="RECORDING.npz",
                   help="recordings saved with Recording.save; none: walk --style on --engines now")
    p.add_argument("--engines", type=engine_list, default=engines_default, help="comma-separated engines to walk on ('all': every "
                   f"engine built; default {engines_default})")
    p.add_argument("--style", type=style_or_none, default="normal", help="walking style of a fresh walk (or none)")
    p.add_argument("--character", type=character_name, default="instant")
    p.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=6.0,
                   help="length of a fresh walk")
    p.add_argument("--hz", type=float_in(0, 2000, low_open=True), default=30.0, help="recording rate of a fresh walk")


def walk_recordings(a) -> list:
    """The recordings a video, view or export command works on: files given, else fresh walks."""
    import locotest
    if a.recordings:
        return [locotest.load_recording(f) for f in a.recordings]
    recs = []
    for engine in engines_arg(a.engines):
        w = locotest.World(engine=engine)
        c = w.add_character(a.character, controller=None if a.style == "none" else a.style)
        rec = w.record(c, hz=a.hz)
        w.run(a.seconds)
        recs.append(rec)
    return recs
