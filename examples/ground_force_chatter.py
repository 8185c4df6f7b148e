"""How much a stance foot's ground force chatters from one physics step to the next, per engine, what is left
of it over a few steps and over a 30 Hz frame's interval, and how far the force arrows of a 30 Hz video tilt from
frame to frame, drawn from one step's force (`grf`) or from the frame's mean (`grf_mean`, what they draw). Writes the `ground-force-chatter` section of
docs/results.md (docs/engines.md#bullet says how the chatter arises).

    .venv/bin/python examples/ground_force_chatter.py                       # ode, ode-quick, bullet; half a minute
    .venv/bin/python examples/ground_force_chatter.py --engines bullet --options two_friction_directions=false
    .venv/bin/python examples/ground_force_chatter.py --results ''          # print only
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

import locotest
from locotest.results import machine, stamp, write_section

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"
# a foot carries weight above this vertical force (N)
LOADED = 100.0
FRAME_HZ = 30.0


def sideways(rec, field: str = "grf") -> np.ndarray:
    """(frames, 2) N: each foot's ground force (`field`: ``grf`` or ``grf_mean``) along the character's left-right
    axis (the heading frame's x)."""
    h = np.asarray(rec.heading, float)
    g = np.asarray(getattr(rec, field), float)
    # heading 0 faces +z; its sideways axis is +x, turned about +y with the heading
    return g[:, :, 0] * np.cos(h)[:, None] - g[:, :, 2] * np.sin(h)[:, None]


def window_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Means of x over consecutive windows of n samples along axis 0 (the tail that does not fill one is left out)."""
    k = len(x) // n
    return x[:k * n].reshape(k, n, *x.shape[1:]).mean(axis=1)


def chatter(rec, cycle_steps: int = 3) -> dict[str, float]:
    """The chatter of a recording made every physics step: over the samples where a foot carries weight, the share
    of consecutive steps whose sideways force changes sign, the median |sideways| / vertical force per step, over
    windows of `cycle_steps` steps and over a 1/30 s frame's interval, and how far a loaded foot ends up sideways
    from where it was loaded, per second of stance (m/s)."""
    dt = float(rec.dt)
    side = sideways(rec)
    up = np.asarray(rec.grf, float)[:, :, 1]
    on = up > LOADED
    both = on[1:] & on[:-1]
    flips = (np.sign(side[1:]) != np.sign(side[:-1]))[both]

    def ratio(s, u):
        loaded = u > LOADED
        return float(np.median(np.abs(s[loaded]) / u[loaded])) if loaded.any() else math.nan

    frame = max(1, int(round(1.0 / (FRAME_HZ * dt))))
    # stance creep: how far a loaded foot ends up sideways from where it was loaded, per second of stance
    feet = [rec.body_names.index(n) for n in ("lFoot", "rFoot")]
    pos = np.asarray(rec.com_world, float)[:, feet]
    h = np.asarray(rec.heading, float)[:, None]
    lateral = pos[:, :, 0] * np.cos(h) - pos[:, :, 2] * np.sin(h)
    moved, loaded_time = 0.0, 0.0
    for f in range(2):
        idx = np.flatnonzero(on[:, f])
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            if len(run) > 1:
                moved += abs(lateral[run[-1], f] - lateral[run[0], f])
                loaded_time += (len(run) - 1) * dt
    creep = moved / loaded_time if loaded_time > 0 else math.nan
    return dict(flips=float(flips.mean()) if flips.size else math.nan, per_step=ratio(side, up),
                cycle=ratio(window_mean(side, cycle_steps), window_mean(up, cycle_steps)),
                frame=ratio(window_mean(side, frame), window_mean(up, frame)), creep=float(creep))


def tilt_change(rec, field: str) -> float:
    """The median change (degrees) from one frame to the next of a loaded foot's force tilt, the angle of its
    sideways part against its vertical one, in `field` (``grf`` or ``grf_mean``) of a recording."""
    side = sideways(rec, field)
    up = np.asarray(getattr(rec, field), float)[:, :, 1]
    tilt = np.degrees(np.arctan2(side, np.maximum(up, 1e-9)))
    both = (up[1:] > LOADED) & (up[:-1] > LOADED)
    return float(np.median(np.abs(np.diff(tilt, axis=0))[both])) if both.any() else math.nan


def measure(engine: str, character: str = "instant", style: str = "normal", settle: float = 3.0,
            seconds: float = 4.0, **options) -> dict[str, float]:
    """Walks `settle` s, then records every physics step and at 30 Hz for `seconds` s and returns ``chatter`` of
    the first, and ``tilt_change`` of the second's one-step and mean forces (``tilt_step``, ``tilt_mean``)."""
    w = locotest.World(engine, **options)
    c = w.add_character(character, controller=style)
    w.run(settle)
    rec = w.record(c, hz=1.0 / w.dt)
    video = w.record(c, hz=FRAME_HZ)
    w.run(seconds)
    out = chatter(rec)
    out["tilt_step"], out["tilt_mean"] = tilt_change(video, "grf"), tilt_change(video, "grf_mean")
    out["fell"] = w.fallen(c)
    return out


def parse_options(items: list[str]) -> dict:
    out = {}
    for it in items:
        k, sep, v = it.partition("=")
        if not sep:
            raise SystemExit(f"--options: expected name=value, got {it!r}")
        low = v.lower()
        out[k] = True if low == "true" else False if low == "false" else float(v)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--engines", default="ode,ode-quick,bullet", help="engines, comma-separated")
    p.add_argument("--characters", default="instant,bipv3")
    p.add_argument("--style", default="normal")
    p.add_argument("--options", nargs="*", default=[], help="engine options name=value (every engine gets them)")
    p.add_argument("--results", default=str(RESULTS), help="results file ('' to print only)")
    a = p.parse_args(argv)
    options = parse_options(a.options)
    engines = [e for e in a.engines.split(",") if e]
    missing = [e for e in engines if e not in locotest.engines()]
    if missing:
        p.error(f"engine not in this build: {', '.join(missing)}")
    lines = ["| character | engine | sign flips per step | \\|sideways\\| / vertical, per step | over 3 steps "
             "| over a 1/30 s frame | loaded foot's sideways creep (mm/s) "
             "| 30 Hz arrow tilt change per frame, one step's force (°) | the same, the frame's mean (°) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for ch in a.characters.split(","):
        for e in engines:
            r = measure(e, ch, a.style, **options)
            fell = " (falls)" if r["fell"] else ""
            lines.append(f"| {ch} | {e}{fell} | {r['flips']:.2f} | {r['per_step']:.3f} | {r['cycle']:.3f} "
                         f"| {r['frame']:.3f} | {1000 * r['creep']:.1f} | {r['tilt_step']:.1f} | {r['tilt_mean']:.1f} |")
    print("\n".join(lines))
    if a.results:
        command = "python examples/ground_force_chatter.py " + " ".join(argv if argv is not None else sys.argv[1:])
        body = ["## Ground-force chatter per physics step", "", stamp(locotest.build_info(), machine()), "", f"Written by `{command.strip()}`.", "",
                f"The {a.style} style, 3 s walked, then every physics step (dt 0.5 ms) recorded for 4 s; only steps "
                f"where a foot carries more than {LOADED:.0f} N count. Sideways is the character's left-right axis. "
                "A sign flip: the foot's sideways force changes sign from one step to the next. The ratios are "
                "medians over the loaded samples, of single steps, of means over 3 steps and of means over a "
                "1/30 s frame's interval (what a 30 Hz recording samples one step of). The creep column is the "
                "loaded foot's sideways creep: how far it ends up sideways from where it was loaded, per second of stance. "
                "The last two come from a 30 Hz recording of the same span: the median change from frame to frame of a "
                "loaded foot's force tilt (its sideways part against its vertical one), of the frame's one physics step "
                "(`grf`) and of the mean over the steps since the previous frame (`grf_mean`, what videos and the "
                "viewer draw)."
                + (f" Options: {', '.join(a.options)}." if a.options else ""), "", "\n".join(lines)]
        print(f"results: {write_section('ground-force-chatter', chr(10).join(body), a.results)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
