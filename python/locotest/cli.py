"""The ``locotest`` command line: walk, compare, stability, push, bench, report, terrain, make-character,
proportions, robustness, sensitivity, video, view, export."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .cli_args import (add_cluster_arguments, character_name, engine_list, engine_name, float_in, input_file, int_in, int_list,
                       output_file, positive_int, style_list, style_name, style_or_none)

# the longest walk a command runs (s): a day of simulated time
MAX_SECONDS = 86400.0


def _engines_arg(s):
    # --engines is parsed by engine_list already; a string still comes from callers of cmd_* in Python
    return engine_list(s) if s is None or isinstance(s, str) else s


def _common(p, engines=True):
    p.add_argument("--character", type=character_name, default="instant",
                   help="instant (the study's, default), bipv3, or a character file")
    if engines:
        p.add_argument("--engines", type=engine_list, default="all",
                       help="comma-separated engine names (default: every engine built)")
    p.add_argument("--processes", type=int_in(1, 1024), default=None, help="worker processes (default: every core)")
    p.add_argument("--no-cache", action="store_true", help="recompute instead of reading the result cache")
    p.add_argument("--csv", type=output_file, default=None, help="also write the table to this CSV file")
    _cluster_args(p)


def _cluster_args(p):
    # the sweep's back end: the local process pool (default), a running Dask scheduler, or a LocalCluster here
    add_cluster_arguments(p)
    p.add_argument("--parquet", type=output_file, default=None, metavar="FILE",
                   help="also write every run of the sweep as one tidy table (Parquet) to this file")


_positive_int = positive_int


# the first probe of the time-step search (ms): experiments.timestep_stability's dt0
STABILITY_DT0_MS = 0.5


def _sweep(a):
    from .experiments import Sweep
    return Sweep(cache_dir=None if a.no_cache else "default", processes=a.processes,
                 scheduler=getattr(a, "scheduler", None), workers=getattr(a, "workers", None))


def _save_runs(sweep, a, folder=None):
    # the sweep's tidy table: --parquet FILE, else runs.parquet beside the figures
    from .experiments.tidy import write_parquet
    path = getattr(a, "parquet", None) or (Path(folder) / "runs.parquet" if folder else None)
    if path and sweep.tables:
        print(f"runs: {write_parquet(sweep.tidy(), path)} ({len(sweep.tidy())} runs)")


def _show(df, a, index=False):
    from .results import markdown_table
    print(markdown_table(df, index=index))
    if getattr(a, "csv", None):
        df.to_csv(a.csv)


def cmd_walk(a):
    import locotest
    from locotest import gait
    w = locotest.World(engine=a.engine, dt=a.dt)
    c = w.add_character(a.character, controller=None if a.style == "none" else a.style)
    ctl = w.controller(c) if a.style != "none" else None
    if ctl is not None:
        for k in ("speed", "step_width", "cycle_duration", "heading"):
            v = getattr(a, k)
            if v is not None:
                setattr(ctl, k, v)
    rec = w.record(c, hz=30)
    res = w.run(a.seconds, progress=not a.quiet)
    s = gait.summarize(rec, ctl, fall_time=res.fell.get(c), physics_steps=res.physics_steps)
    print(gait.format_summary(s, engine=a.engine, style=a.style, character=a.character))
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"walk_{Path(a.character).stem}_{a.style}_{a.engine}.png"
        gait.plot_walk(rec, s, path, title=f"{a.character} / {a.style} on {a.engine}")
        print(f"plot: {path}")
        if a.video_seconds > 0:
            _walk_video(rec, path.with_suffix(".mp4"), a.video_seconds, progress=not a.quiet)


def _walk_video(rec, path: Path, seconds: float, progress: bool) -> None:
    from .render import render_video
    end = min(float(rec.time[-1]), float(rec.time[0]) + seconds)
    v = render_video(rec, path, start=float(rec.time[0]), end=end, grf=True, progress=progress)
    print(f"video: {v.path} ({v.duration:.1f} s, {v.width}x{v.height})")


def cmd_compare(a):
    from . import experiments as ex
    styles = a.styles or ex.STUDY_STYLES
    with _sweep(a) as sweep:
        df = ex.deviation(a.character, _engines_arg(a.engines), styles, baseline=a.baseline, seconds=a.seconds,
                          first_step=a.first_step, steps=a.steps, sweep=sweep)
        _save_runs(sweep, a)
    _show(df, a, index=True)


def cmd_stability(a):
    from . import experiments as ex
    with _sweep(a) as sweep:
        df = ex.timestep_stability(a.character, _engines_arg(a.engines), seconds=a.seconds,
                                   resolution=a.resolution * 1e-3, dt0=STABILITY_DT0_MS * 1e-3,
                                   dt_max=a.dt_max * 1e-3, sweep=sweep)
        _save_runs(sweep, a)
    _show(df, a)


def cmd_push(a):
    from . import experiments as ex
    with _sweep(a) as sweep:
        df = ex.push_recovery(a.character, _engines_arg(a.engines), force=(a.sideways, 0.0, -a.back), body=a.body,
                              cycle=a.cycle, duration=a.duration, sweep=sweep)
        _save_runs(sweep, a)
    _show(df, a)


def _grid_arg(s: str):
    # "100:1200:100" (first:last:step) or "100,200,400"
    import numpy as np
    try:
        if ":" in s:
            lo, hi, step = (float(x) for x in s.split(":"))
            if step <= 0:
                raise ValueError
            return tuple(float(v) for v in np.arange(lo, hi + step / 2, step))
        return tuple(float(x) for x in s.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST:LAST:STEP or comma-separated magnitudes (N), got {s!r}") \
            from None


def _analysis_out(a):
    out = Path(a.out) if a.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    return out


def cmd_robustness(a):
    from .experiments import robustness as rb
    from .plotting import save
    out = _analysis_out(a)
    with _sweep(a) as sweep:
        df = rb.robustness_map(a.character, _engines_arg(a.engines), a.style, directions=a.directions,
                               phases=a.phases, body=a.body, duration=a.duration, onset_step=a.onset_step,
                               window=a.window, grid=a.grid, bisections=a.bisections, sweep=sweep)
        _save_runs(sweep, a, out)
    print("largest push survived (N), survived / first failing, per engine, onset phase and direction:")
    _show(rb.robustness_table(df), a)
    print()
    print(_table(rb.robustness_summary(df)))
    if out is not None:
        save(rb.polar_figure(df), out / "robustness_polar.png")
        df.to_csv(out / "robustness.csv", index=False)
        print(f"figure: {out / 'robustness_polar.png'}")


def cmd_sensitivity(a):
    from .experiments import knobs as kn
    from .plotting import save
    out = _analysis_out(a)
    engines = _engines_arg(a.engines)
    with _sweep(a) as sweep:
        res = kn.sensitivity(a.character, engines, a.style, seconds=a.seconds, n=a.n, seed=a.seed, sweep=sweep)
        _save_runs(sweep, a, out)
    for e in engines:
        print(f"\n{e}: knobs ranked by the total Sobol index of the motion distance")
        print(_table(kn.ranking_table(res["ranking"], e)))
    if getattr(a, "csv", None):
        res["ranking"].to_csv(a.csv, index=False)
    if out is not None:
        for e in engines:
            save(kn.tornado_figure(res["oat"], e), out / f"tornado_{e}.png")
        res["ranking"].to_csv(out / "sensitivity.csv", index=False)
        print(f"figures: {out}/tornado_*.png")


def _table(df):
    from .results import markdown_table
    return markdown_table(df)


def _add_robustness(sub):
    from .experiments.robustness import DEFAULT_GRID
    p = sub.add_parser("robustness", help="robustness map: the largest push survived per engine, direction "
                       "and onset phase")
    _common(p)
    p.add_argument("--style", type=style_name, default="normal")
    p.add_argument("--directions", type=_positive_int, default=16, help="horizontal directions (default 16)")
    p.add_argument("--phases", type=_positive_int, default=4, help="onset phases per step (default 4)")
    p.add_argument("--body", default="torso", help="pushed body (default torso)")
    p.add_argument("--duration", type=float_in(0, 100, low_open=True), default=0.2, help="push duration (s)")
    p.add_argument("--onset-step", dest="onset_step", type=int_in(0, 10000), default=6, help="gait step pushed, from 0 (default 6)")
    p.add_argument("--window", type=float_in(0, 3600, low_open=True), default=4.0, help="seconds after the push within which a fall counts")
    p.add_argument("--grid", type=_grid_arg, default=DEFAULT_GRID, metavar="FIRST:LAST:STEP",
                   help="magnitudes (N) tried up to the first failure (default 100:1200:100)")
    p.add_argument("--bisections", type=int_in(0, 30), default=3, help="halvings after the first failure (default 3)")
    p.add_argument("--out", default="out/robustness", help="folder for the figure, CSV and runs.parquet ('' for none)")
    p.set_defaults(fn=cmd_robustness)


def _add_sensitivity(sub):
    p = sub.add_parser("sensitivity", help="engine-knob sensitivity: one at a time and Sobol (SALib), per engine")
    _common(p)
    p.add_argument("--style", type=style_name, default="normal")
    p.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=8.0, help="length of each walk (s)")
    p.add_argument("--n", type=_positive_int, default=16, help="Sobol base samples, a power of 2 (n (k + 2) walks "
                   "for k knobs)")
    p.add_argument("--seed", type=int_in(0, 2**31 - 1), default=0)
    p.add_argument("--out", default="out/sensitivity", help="folder for the tornado charts, CSV and runs.parquet "
                   "('' for none)")
    p.set_defaults(fn=cmd_sensitivity)


def cmd_bench(a):
    from . import bench
    bench.main(a)


def cmd_report(a):
    from .report import build_report
    results = Path(a.results) if a.results else None
    if results is not None and not results.parent.is_dir():
        print(f"no folder {results.parent}: the results file is not written")
        results = None
    with _sweep(a) as sweep:
        path = build_report(a.out, quick=a.quick, character=a.character, engines=_engines_arg(a.engines),
                            processes=a.processes, cache=None if a.no_cache else "default", results=results,
                            sweep=sweep)
        _save_runs(sweep, a)
    print(f"report: {path}")
    if results is not None:
        print(f"results: {results} (sections 'report' and 'robustness-sensitivity')")


def cmd_terrain(a):
    from .experiments import terrain as tx
    argv = ["--engines", a.engines] + (["--quick"] if a.quick else []) + \
        (["--with-registered"] if a.with_registered else []) + \
        (["--seconds", str(a.seconds)] if a.seconds is not None else []) + \
        (["--processes", str(a.processes)] if a.processes else []) + (["--no-cache"] if a.no_cache else []) + \
        (["--markdown", a.markdown] if a.markdown else []) + (["--figure", a.figure] if a.figure else []) + \
        (["--scheduler", a.scheduler] if a.scheduler else []) + (["--workers", str(a.workers)] if a.workers else [])
    tx.main(argv)


def add_terrain_parser(sub):
    """`locotest terrain`: the normal walk on slopes and stairs (locotest.experiments.terrain)."""
    t = sub.add_parser("terrain", help="the normal walk on slopes up and down and on stairs, per engine")
    t.add_argument("--engines", default="all", help="comma-separated engine names (default: every registered one)")
    t.add_argument("--with-registered", dest="with_registered", action="store_true",
                   help="also load the example plugin (ode-plugin) and register mujoco-python")
    t.add_argument("--quick", action="store_true",
                   help="the quick report's size: four slopes, the flat ground and the stairs twice, 10 s walks")
    t.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=None, help="length of each walk (default 20, quick 10)")
    t.add_argument("--processes", type=int_in(1, 1024), default=None, help="worker processes (default: every core)")
    t.add_argument("--no-cache", dest="no_cache", action="store_true")
    add_cluster_arguments(t)
    t.add_argument("--markdown", nargs="?", type=output_file, const="docs/results.md", default=None, metavar="FILE",
                   help="write the 'terrain' section of this results file (default docs/results.md)")
    t.add_argument("--figure", type=output_file, default=None, metavar="PNG", help="save the figure here")
    t.set_defaults(fn=cmd_terrain)


def cmd_make_character(a):
    from .character_generator import make_character
    params = {k: getattr(a, k) for k in _CHARACTER_PARAMETERS if getattr(a, k) is not None}
    try:
        d = make_character(a.path, name=a.name or Path(a.path).stem, **params)
    except (ValueError, TypeError) as e:
        raise SystemExit(f"locotest make-character: {e}")
    print(f"{a.path}: {d['description']}")


_CHARACTER_PARAMETERS = {
    "height": "standing height, sole to the top of the head (m; default instant's 1.762506); sets the head unit",
    "thigh": "thigh length as a ratio to instant's", "shin": "shin length as a ratio to instant's",
    "upper_arm": "upper-arm length as a ratio to instant's", "forearm": "forearm length as a ratio to instant's",
    "trunk": "trunk (hip to neck) as a ratio to instant's",
    "hip_width": "hip spacing and pelvis width as a ratio to instant's",
    "foot_length": "foot and toe length as a ratio to instant's", "foot_width": "foot width as a ratio to instant's",
    "density": "kg/m^3 of every nominal solid (default 900)", "mass": "total mass (kg); sets the density instead",
}


def add_make_character_command(sub):
    """`locotest make-character PATH --height ... --thigh ...`: a character file from a few proportions."""
    from .character_generator import BOUNDS
    m = sub.add_parser("make-character", help="write a character file of other proportions (the original "
                       "editor's construction; the defaults give instant)")
    m.add_argument("path", help="the character file to write (JSON)")
    m.add_argument("--name", default=None, help="the character's name (default: the file's stem)")
    for k, text in _CHARACTER_PARAMETERS.items():
        lo, hi, _ = BOUNDS[k]
        m.add_argument("--" + k.replace("_", "-"), dest=k, type=float_in(lo, hi), default=None,
                       help=f"{text}; {lo:g} to {hi:g}")
    m.set_defaults(fn=cmd_make_character)


def add_proportions_command(sub):
    """`locotest proportions ...`: the styles on generated characters (locotest.experiments.proportions)."""
    from .experiments import proportions
    q = sub.add_parser("proportions", help="styles on generated characters over heights and leg lengths, per "
                       "engine (the 'proportions' section of docs/results.md with --markdown)")
    proportions.add_arguments(q)

    def run(a):
        import sys
        proportions.run_args(a, "locotest " + " ".join(sys.argv[1:]))
    q.set_defaults(fn=run)


def _walk_recordings(a) -> list:
    """The recordings a video, view or export command works on: files given, else fresh walks."""
    import locotest
    if a.recordings:
        return [locotest.load_recording(f) for f in a.recordings]
    recs = []
    for engine in _engines_arg(a.engines):
        w = locotest.World(engine=engine)
        c = w.add_character(a.character, controller=None if a.style == "none" else a.style)
        rec = w.record(c, hz=a.hz)
        w.run(a.seconds)
        recs.append(rec)
    return recs


def _recording_source(p, engines_default="ode"):
    p.add_argument("recordings", nargs="*", metavar="RECORDING.npz",
                   help="recordings saved with Recording.save; none: walk --style on --engines now")
    p.add_argument("--engines", type=engine_list, default=engines_default, help="comma-separated engines to walk on ('all': every "
                   f"engine built; default {engines_default})")
    p.add_argument("--style", type=style_or_none, default="normal", help="walking style of a fresh walk (or none)")
    p.add_argument("--character", type=character_name, default="instant")
    p.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=6.0,
                   help="length of a fresh walk")
    p.add_argument("--hz", type=float_in(0, 2000, low_open=True), default=30.0, help="recording rate of a fresh walk")


def cmd_video(a):
    from .render import render_video
    recs = _walk_recordings(a)
    v = render_video(recs, a.out, fps=a.fps, width=a.width, height=a.height, layout=a.layout, view=a.view,
                     start=a.start, end=a.end, grf=a.grf, pushes=not a.no_pushes, samples=a.samples,
                     progress=not a.quiet)
    print(f"video: {v.path} ({v.frames} frames, {v.width}x{v.height}, {v.fps:g} fps, {v.duration:.2f} s)")


def add_video_parser(sub):
    v = sub.add_parser("video", help="render recordings (or fresh walks) to an H.264 MP4 or a GIF")
    _recording_source(v)
    v.add_argument("--out", type=output_file, default="out/walk.mp4", help="the .mp4 or .gif to write")
    v.add_argument("--layout", default="side", choices=["side", "overlay"], help="engines side by side or overlaid")
    v.add_argument("--view", default="side", choices=["side", "front", "free"])
    v.add_argument("--fps", type=float_in(0, 240, low_open=True), default=30.0)
    v.add_argument("--width", type=int_in(16, 7680), default=640)
    v.add_argument("--height", type=int_in(16, 4320), default=480)
    v.add_argument("--start", type=float_in(0, MAX_SECONDS), default=None, help="first instant (s)")
    v.add_argument("--end", type=float_in(0, MAX_SECONDS), default=None, help="last instant (s)")
    v.add_argument("--grf", action="store_true", help="draw the ground reaction forces")
    v.add_argument("--no-pushes", dest="no_pushes", action="store_true", help="do not draw pushes")
    v.add_argument("--samples", type=int_in(0, 16), default=0, help="multisampling (0 fastest, 4 smoother)")
    v.add_argument("--quiet", action="store_true")
    v.set_defaults(fn=cmd_video)


def cmd_view(a):
    from .viewer import view
    view(_walk_recordings(a), port=a.port, host=a.host, layout=a.layout, block=True)


def add_view_parser(sub):
    v = sub.add_parser("view", help="serve an interactive 3D page of recordings (or fresh walks) on localhost")
    _recording_source(v)
    v.add_argument("--port", type=int_in(0, 65535), default=8080)
    v.add_argument("--host", default="127.0.0.1")
    v.add_argument("--layout", default="side", choices=["side", "overlay"])
    v.set_defaults(fn=cmd_view)


def cmd_export(a):
    import locotest
    from . import export
    out = Path(a.out) if a.out else Path(f"{Path(a.character).stem}.{ {'mjcf': 'xml'}.get(a.format, a.format) }")
    if not out.parent.is_dir():
        raise SystemExit(f"locotest export: folder {out.parent} does not exist")
    if a.format == "bvh":
        recs = _walk_recordings(a)
        if len(recs) != 1:
            raise SystemExit(f"locotest export: bvh takes one recording, got {len(recs)}")
        export.recording_to_bvh(recs[0], out, scale=a.scale)
    elif a.recordings:
        rec = locotest.load_recording(a.recordings[0])
        if a.format == "mjcf":
            export.model_to_mjcf(rec.model, out, up=a.up)
        else:
            export.model_to_urdf(rec.model, out)
    else:
        w = locotest.World("ode")
        c = w.add_character(a.character)
        if a.format == "mjcf":
            w.to_mjcf(c, out, up=a.up)
        else:
            export.model_to_urdf(locotest._core.character_model(locotest.character_path(a.character)), out,
                                 limits=w.joint_limits(c))
    print(f"{a.format}: {out}")


def add_export_parser(sub):
    e = sub.add_parser("export", help="the character as MJCF or URDF, a recording as BVH")
    _recording_source(e)
    e.add_argument("--format", required=True, choices=["mjcf", "urdf", "bvh"])
    e.add_argument("--out", type=output_file, default=None, help="file to write (default <character>.xml/.urdf/.bvh)")
    e.add_argument("--up", default="z", choices=["z", "y"], help="MJCF: z up (MuJoCo's viewer) or y up (locotest's)")
    e.add_argument("--scale", type=float_in(0, 1e6, low_open=True), default=1.0, help="BVH: length unit per metre (100 for centimetres)")
    e.set_defaults(fn=cmd_export)


def build_parser():
    import locotest
    p = argparse.ArgumentParser(prog="locotest", description="One walking controller, many physics engines: "
                                "walk, compare engines and reproduce the LocoTest study.")
    sub = p.add_subparsers(dest="command", required=True)

    w = sub.add_parser("walk", help="walk one style on one engine, print a summary and save a plot")
    w.add_argument("--engine", type=engine_name, default="ode", help=f"one of {', '.join(locotest.engines())}")
    w.add_argument("--style", type=style_or_none, default="normal",
                   help=f"one of {', '.join(locotest.styles())}, a controller file, or none")
    w.add_argument("--character", type=character_name, default="instant")
    w.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0)
    w.add_argument("--dt", type=float_in(0, 0.1, low_open=True), default=0.0005, help="physics step (s), (0, 0.1]")
    w.add_argument("--speed", type=float_in(-100, 100), default=None,
                   help="desired forward speed (m/s); default the style's")
    w.add_argument("--step-width", dest="step_width", type=float_in(0, 10), default=None)
    w.add_argument("--cycle-duration", dest="cycle_duration", type=float_in(0.01, 100), default=None,
                   help="step duration (s)")
    w.add_argument("--heading", type=float_in(-1000, 1000), default=None, help="requested heading (rad)")
    w.add_argument("--out", default="out", help="folder for the plot and the video ('' for none)")
    w.add_argument("--video-seconds", dest="video_seconds", type=float_in(0, 3600), default=6.0,
                   help="length of the MP4 written beside the plot (s; 0 for none)")
    w.add_argument("--quiet", action="store_true")
    w.set_defaults(fn=cmd_walk)

    c = sub.add_parser("compare", help="Table 5: motion distance of every style on every engine to a baseline engine")
    _common(c)
    c.add_argument("--baseline", type=engine_name, default="ode")
    c.add_argument("--styles", type=style_list, default=None, help="comma-separated styles (default: the study's nine)")
    c.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=30.0)
    c.add_argument("--first-step", dest="first_step", type=int_in(0, 10_000), default=5,
                   help="first gait step compared")
    c.add_argument("--steps", type=int_in(1, 10_000), default=10, help="gait steps compared")
    c.set_defaults(fn=cmd_compare)

    s = sub.add_parser("stability", help="Table 6: the largest stable, upright and faithful time steps per engine")
    _common(s)
    s.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0,
                   help="length of each probe walk")
    s.add_argument("--resolution", type=float_in(0.001, 100), default=0.1,
                   help="bisection resolution (ms), [0.001, 100]")
    s.add_argument("--dt-max", dest="dt_max", type=float_in(STABILITY_DT0_MS, 1000, low_open=True), default=32.0,
                   help=f"search limit (ms), above the first probe's {STABILITY_DT0_MS} ms, at most 1000")
    s.set_defaults(fn=cmd_stability)

    u = sub.add_parser("push", help="Table 7: push recovery of the normal walk")
    _common(u)
    u.add_argument("--back", type=float_in(-1e5, 1e5), default=250.0, help="backward force (N)")
    u.add_argument("--sideways", type=float_in(-1e5, 1e5), default=150.0, help="force to the character's left (N)")
    u.add_argument("--body", default="torso")
    u.add_argument("--cycle", type=int_in(3, 1000), default=10,
                   help="cycle (counted from 1) at whose start the push begins; at least 3, since the two before "
                   "it are the reference")
    u.add_argument("--duration", type=float_in(0, 60, low_open=True), default=0.2, help="push duration (s)")
    u.set_defaults(fn=cmd_push)

    b = sub.add_parser("bench", help="cost per step: engines x characters x threads, against the bare engine")
    b.add_argument("--engines", type=engine_list, default="all")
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
    b.set_defaults(fn=cmd_bench)

    r = sub.add_parser("report", help="all four tables as Markdown, with figures, into a folder")
    _common(r)
    r.add_argument("--out", default="report")
    r.add_argument("--quick", action="store_true", help="short runs: the whole report in a few minutes")
    r.add_argument("--results", default="docs/results.md", metavar="FILE",
                   help="also write the tables into the 'report' section of this results file, when its folder "
                   "exists (default docs/results.md; '' for none)")
    r.set_defaults(fn=cmd_report)
    add_terrain_parser(sub)
    add_make_character_command(sub)
    add_proportions_command(sub)
    add_video_parser(sub)
    add_view_parser(sub)
    add_export_parser(sub)
    _add_robustness(sub)
    _add_sensitivity(sub)
    return p


def _subparser(p, name):
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name]
    return p


def _check(p, args):
    # what one argument's type cannot see: how two arguments relate
    if args.command == "stability" and args.resolution >= args.dt_max - STABILITY_DT0_MS:
        _subparser(p, "stability").error(
            f"argument --resolution: expected less than --dt-max minus {STABILITY_DT0_MS} ms "
            f"({args.dt_max - STABILITY_DT0_MS:g} ms), got {args.resolution:g}")
    if args.command == "push":
        try:
            names = _body_names(args.character)
        except ValueError as e:
            _subparser(p, "push").error(f"argument --character: {e}")
        if args.body not in names:
            _subparser(p, "push").error(f"argument --body: unknown body {args.body!r}; {args.character} has: "
                                        f"{', '.join(names)}")


def _body_names(character: str) -> list[str]:
    import locotest
    return [b["name"] for b in locotest._core.character_model(locotest.character_path(character))["bodies"]]


def main(argv=None):
    p = build_parser()
    args = p.parse_args(argv)
    _check(p, args)
    try:
        args.fn(args)
    except (ValueError, FileNotFoundError) as e:
        # a user's mistake that only the library could see (a body name, a file's content): its message, no traceback
        print(f"locotest {args.command}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(f"locotest {args.command}: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    main()
