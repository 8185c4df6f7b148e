"""``locotest export``: the character as MJCF or URDF, a recording as BVH."""
from __future__ import annotations

from pathlib import Path

from .args import float_in, output_file
from .common import recording_arguments, walk_recordings

HELP = "the character as MJCF or URDF, a recording as BVH"


def add_arguments(e) -> None:
    recording_arguments(e)
    e.add_argument("--format", required=True, choices=["mjcf", "urdf", "bvh"])
    e.add_argument("--out", type=output_file, default=None, help="file to write (default <character>.xml/.urdf/.bvh)")
    e.add_argument("--up", default="z", choices=["z", "y"], help="MJCF: z up (MuJoCo's viewer) or y up (locotest's)")
    e.add_argument("--scale", type=float_in(0, 1e6, low_open=True), default=1.0, help="BVH: length unit per metre (100 for centimetres)")


def _out(a) -> Path:
    return Path(a.out) if a.out else Path(f"{Path(a.character).stem}.{ {'mjcf': 'xml'}.get(a.format, a.format) }")


def check(p, a) -> None:
    # refused before any walk: a BVH of more than one recording, more than one character to export
    from .common import engines_arg
    count = len(a.recordings) if a.recordings else len(engines_arg(a.engines))
    if a.format == "bvh" and count != 1:
        what = "recording files" if a.recordings else "engines in --engines"
        p.error(f"argument --format: bvh takes one recording, got {count} {what}")
    if a.format != "bvh" and len(a.recordings) > 1:
        p.error(f"argument --format: {a.format} exports one character, got {len(a.recordings)} recording files")
    out = _out(a)
    if not out.parent.is_dir():
        p.error(f"argument --out: no folder {str(out.parent)!r} to write {str(out)!r} into")


def run(a) -> None:
    import locotest
    from .. import export
    out = _out(a)
    if a.format == "bvh":
        recs = walk_recordings(a)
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
