"""Recordings as files: ``Recording.save`` and ``locotest.load_recording`` (docs/visualisation.md).

The file is an NPZ (``numpy.savez_compressed``): one array per recorded field, under the
field's name, and ``meta`` a 0-d string array holding JSON (format name and version, engine, dt, rate,
names, the character model, the pushes). It loads with ``allow_pickle=False``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FORMAT = "locotest-recording"
VERSION = 1


def save_recording(rec, path) -> Path:
    """Writes a recording to ``path`` (``.npz``); returns the path written."""
    from .world import Recording
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    if path.parent and not path.parent.is_dir():
        raise ValueError(f"path: folder {path.parent} does not exist")
    meta = dict(format=FORMAT, version=VERSION, **rec.metadata())
    arrays = {k: np.asarray(getattr(rec, k)) for k in Recording._FIELDS}
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
    return path


def load_recording(path):
    """Reads a recording written by ``Recording.save``.

    Returns:
        A ``locotest.Recording`` that holds its frames itself: every analysis, video, viewer and export
        takes it like a live one.

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is not a locotest recording, or a field is missing or has the wrong shape.
    """
    from .world import Recording
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no recording file {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not an NPZ file ({e})") from e
    if "meta" not in data:
        raise ValueError(f"{path}: no 'meta' entry; not a locotest recording")
    try:
        meta = json.loads(str(data["meta"]))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: meta is not JSON ({e})") from e
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: format is {meta.get('format')!r}, expected {FORMAT!r}")
    if meta.get("version") != VERSION:
        raise ValueError(f"{path}: version {meta.get('version')!r}; this locotest reads version {VERSION}")
    missing = [k for k in Recording._FIELDS if k not in data]
    if missing:
        raise ValueError(f"{path}: missing field(s) {', '.join(missing)}")
    frames, nb, nj = len(data["time"]), len(meta["body_names"]), len(meta["joint_names"])
    shapes = dict(time=(frames,), com_world=(frames, nb, 3), com_root=(frames, nb, 3), orientations=(frames, nb, 4),
                  root_position=(frames, 3), root_orientation=(frames, 4), heading=(frames,), stance=(frames,),
                  phase=(frames,), cycle=(frames,), grf=(frames, 2, 3), joint_angles=(frames, nj, 3))
    for k, shape in shapes.items():
        if data[k].shape != shape:
            raise ValueError(f"{path}: field {k} has shape {data[k].shape}, expected {shape}")
    return Recording._from_arrays(data, meta)
