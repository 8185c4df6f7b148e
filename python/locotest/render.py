"""Videos of recordings: MuJoCo's renderer draws the collision shapes, shaded, on a ground grid and the
terrain each recording walked on, with a camera that tracks the pelvis; ffmpeg (imageio-ffmpeg) encodes H.264
MP4 or GIF (docs/visualisation.md).

It renders headless through EGL on Mesa's software rasteriser (``MUJOCO_GL=egl``, the default set here) or
OSMesa (``MUJOCO_GL=osmesa``); the Debian packages are in tools/bootstrap.sh.
"""
from __future__ import annotations

import base64
import itertools
import math
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from . import recording as _recording
from .scene import (TERRAIN_RGB, Sampler, check_recordings, colour, distinct_terrains, ground_height, instants,
                    quat_from_to, quat_to_z_up, terrain_of, to_z_up)

VIEWS = ("side", "front", "free")
LAYOUTS = ("side", "overlay")
# azimuth (deg) of each view in the z-up frame: side sees the character's right, walking left to right;
# front sees its face
_AZIMUTH = {"side": 90.0, "front": 180.0, "free": 135.0}


def _mujoco():
    # MuJoCo picks its GL backend from MUJOCO_GL when it is imported (GLFW, which needs a display, when
    # unset): headless EGL unless told otherwise, also when mujoco was imported before us
    backend = os.environ.setdefault("MUJOCO_GL", "egl").lower().strip()
    import mujoco
    from mujoco.rendering.classic import gl_context
    if getattr(gl_context, "_MUJOCO_GL", backend) != backend and backend in ("egl", "osmesa"):
        if backend == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.osmesa import GLContext
        gl_context.GLContext = GLContext
        gl_context._MUJOCO_GL = backend
    return mujoco


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _terrain_xml(terrains: Sequence, rgba: str) -> list[str]:
    """Static geoms of terrain pieces, z up: each box with its pose and full size, each half-space as a plane."""
    out = []
    for t in terrains:
        for c, q, size in t.boxes:
            half = np.abs(to_z_up(np.asarray(size, float) * 0.5))
            out.append(f'<geom type="box" pos="{_fmt(to_z_up(c))}" quat="{_fmt(quat_to_z_up(np.asarray(q, float)))}" '
                       f'size="{_fmt(half)}" rgba="{rgba}"/>')
        for n, p in t.planes:
            quat = quat_from_to([0.0, 0.0, 1.0], to_z_up(n))
            out.append(f'<geom type="plane" pos="{_fmt(to_z_up(p))}" quat="{_fmt(quat)}" size="200 200 0.1" '
                       f'rgba="{rgba}"/>')
    return out


def scene_xml(models: Sequence[dict], colours: Sequence[tuple], width: int, height: int,
              shadows: bool = True, samples: int = 0, terrains: Sequence = (), ground: float = 0.0) -> str:
    """MJCF of a picture: the ground grid at height ``ground``, the terrain pieces, a light, and each
    character's bodies as mocap bodies (z up) named ``c{i}/{body}`` carrying the character's collision shapes
    in its CM frame."""
    parts = [
        '<mujoco model="locotest-scene">',
        f'<visual><global offwidth="{width}" offheight="{height}"/>'
        f'<quality shadowsize="{2048 if shadows else 0}" offsamples="{int(samples)}"/>'
        '<headlight ambient="0.5 0.5 0.5" diffuse="0.35 0.35 0.35" specular="0.05 0.05 0.05"/>'
        '<map znear="0.02" zfar="60" shadowclip="4"/><rgba haze="0.9 0.92 0.95 1"/></visual>',
        '<asset><texture name="grid" type="2d" builtin="checker" rgb1="0.86 0.87 0.88" rgb2="0.78 0.79 0.81" '
        'mark="edge" markrgb="0.55 0.56 0.58" width="200" height="200"/>'
        '<texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.94 0.97" rgb2="0.75 0.8 0.88" '
        'width="64" height="64"/>'
        '<material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/></asset>',
        '<worldbody><light directional="true" pos="0 0 6" dir="-0.3 -0.5 -1" diffuse="0.9 0.9 0.9" '
        'ambient="0.15 0.15 0.15" specular="0.2 0.2 0.2" castshadow="true"/>'
        f'<geom name="ground" type="plane" pos="0 0 {float(ground):.9g}" size="200 200 0.1" material="grid"/>',
        *_terrain_xml(terrains, _fmt((*TERRAIN_RGB, 1.0))),
    ]
    for i, (model, rgb) in enumerate(zip(models, colours)):
        rgba = _fmt((*rgb, 1.0))
        for b in model["bodies"]:
            parts.append(f'<body name="c{i}/{b["name"]}" mocap="true">')
            for s in b["shapes"]:
                if s["type"] == "capsule":
                    a, c = to_z_up(s["p1"]), to_z_up(s["p2"])
                    if np.linalg.norm(a - c) < 1e-9:
                        parts.append(f'<geom type="sphere" pos="{_fmt(a)}" size="{s["radius"]:.9g}" rgba="{rgba}"/>')
                    else:
                        parts.append(f'<geom type="capsule" fromto="{_fmt(np.r_[a, c])}" size="{s["radius"]:.9g}" '
                                     f'rgba="{rgba}"/>')
                elif s["type"] == "box":
                    half = np.abs(to_z_up(np.asarray(s["size"]) * 0.5))
                    parts.append(f'<geom type="box" pos="{_fmt(to_z_up(s["center"]))}" size="{_fmt(half)}" '
                                 f'rgba="{rgba}"/>')
                elif s["type"] == "sphere":
                    parts.append(f'<geom type="sphere" pos="{_fmt(to_z_up(s["center"]))}" size="{s["radius"]:.9g}" '
                                 f'rgba="{rgba}"/>')
                else:
                    raise ValueError(f"body {b['name']}: unknown shape type {s['type']!r}")
            parts.append("</body>")
    parts.append("</worldbody></mujoco>")
    return "".join(parts)


def _font(size: int):
    from PIL import ImageFont
    from matplotlib import font_manager
    try:
        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except OSError:
        return ImageFont.load_default()


class _Panel:
    """One view of a picture: a MuJoCo model of its characters, a renderer and a tracking camera."""

    def __init__(self, recs: list, samplers: list, colours: list, width: int, height: int, view: str,
                 azimuth: float | None, elevation: float, distance: float | None, shadows: bool, samples: int):
        mj = _mujoco()
        self.mj = mj
        self.samplers = samplers
        self.terrains = [terrain_of(r) for r in recs]
        self.model = mj.MjModel.from_xml_string(scene_xml([r.model for r in recs], colours, width, height,
                                                          shadows, samples, terrains=distinct_terrains(recs),
                                                          ground=ground_height(recs)))
        self.data = mj.MjData(self.model)
        self.renderer = mj.Renderer(self.model, height, width, max_geom=2000)
        self.mocap = []
        for i, r in enumerate(recs):
            ids = [mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, f"c{i}/{b['name']}") for b in r.model["bodies"]]
            self.mocap.append(np.array([self.model.body_mocapid[k] for k in ids]))
        self.roots = [r.model["root"] for r in recs]
        self.feet = [[r.body_names.index(n) for n in ("lFoot", "rFoot")] if {"lFoot", "rFoot"} <= set(r.body_names)
                     else None for r in recs]
        self.cam = mj.MjvCamera()
        self.cam.type = mj.mjtCamera.mjCAMERA_FREE
        self.cam.azimuth = _AZIMUTH[view] if azimuth is None else float(azimuth)
        self.cam.elevation = float(elevation)
        height0 = max(float(r.height) for r in recs)
        self.cam.distance = 1.9 * height0 if distance is None else float(distance)
        self.look_height = 0.5 * height0
        # the overlay's spread of characters widens the view
        if distance is None and len(recs) > 1:
            p0 = np.array([to_z_up(r.com_world[0][r.model["root"]]) for r in recs])
            self.cam.distance += float(np.ptp(p0[:, 1]))

    def render(self, t: float, grf: bool, pushes: bool, grf_scale: float, push_scale: float) -> np.ndarray:
        mj = self.mj
        frames = [s.at(t) for s in self.samplers]
        for f, mocap in zip(frames, self.mocap):
            self.data.mocap_pos[mocap] = to_z_up(f.positions)
            self.data.mocap_quat[mocap] = quat_to_z_up(f.orientations)
        mj.mj_kinematics(self.model, self.data)
        roots = np.array([to_z_up(f.positions[r]) for f, r in zip(frames, self.roots)])
        look = roots.mean(axis=0)
        # level with the ground under the characters: on a staircase or a slope the camera climbs with them
        under = np.mean([t.height_at(f.positions[r][0], f.positions[r][2])
                         for t, f, r in zip(self.terrains, frames, self.roots)])
        self.cam.lookat[:] = (look[0], look[1], self.look_height + under)
        self.renderer.update_scene(self.data, camera=self.cam)
        scn = self.renderer.scene
        for k, f in enumerate(frames):
            if grf and self.feet[k] is not None:
                # beside the foot, outwards, so that the leg does not hide it
                left = np.array([math.cos(f.heading), 0.0, -math.sin(f.heading)])
                for side, body in enumerate(self.feet[k]):
                    force = f.grf[side]
                    if np.linalg.norm(force) > 1.0:
                        base = f.positions[body] + (0.14 if side == 0 else -0.14) * left
                        base[1] = self.terrains[k].height_at(base[0], base[2])
                        self._arrow(scn, to_z_up(base), to_z_up(base + grf_scale * force), (0.1, 0.75, 0.2, 1), 0.025)
            if pushes:
                names = self.samplers[k].names
                for p in f.pushes:
                    at = f.positions[names.index(p["body"])]
                    force = np.asarray(p["force"], float)
                    self._arrow(scn, to_z_up(at - push_scale * force), to_z_up(at), (0.9, 0.1, 0.1, 1), 0.03)
        return self.renderer.render()

    def _arrow(self, scn, a, b, rgba, width):
        if scn.ngeom >= scn.maxgeom or np.linalg.norm(b - a) < 1e-6:
            return
        mj = self.mj
        g = scn.geoms[scn.ngeom]
        mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, np.float32))
        mj.mjv_connector(g, mj.mjtGeom.mjGEOM_ARROW, width, np.asarray(a, float), np.asarray(b, float))
        g.category = mj.mjtCatBit.mjCAT_DECOR
        scn.ngeom += 1

    def close(self):
        self.renderer.close()


def _grid(n: int) -> tuple[int, int]:
    cols = n if n <= 3 else math.ceil(math.sqrt(n))
    return cols, math.ceil(n / cols)


def check_options(*, layout: str = "side", view: str = "side", width: int = 640, height: int = 480,
                  fps: float = 30.0, start: float | None = None, end: float | None = None, samples: int = 0,
                  azimuth: float | None = None, elevation: float = -12.0, distance: float | None = None,
                  grf_scale: float = 0.0015, push_scale: float = 0.004, path=None, **_others) -> None:
    """Checks a picture's settings without its recordings (those ``render_frames`` and ``render_video``
    take; others are left to them), so that a caller can refuse them before it walks: a ValueError naming
    the setting. ``path`` is the file ``render_video`` would write (.mp4 or .gif, in a folder that exists)."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    if view not in VIEWS:
        raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 16 or v > 4096 or v % 2:
            raise ValueError(f"{name} must be an even number of pixels in 16..4096, got {v!r}")
    if not _number(fps) or not 0 < fps <= 1000:
        raise ValueError(f"fps must be a number > 0 and at most 1000, got {fps!r}")
    for name, v in (("start", start), ("end", end)):
        if v is not None and not _number(v):
            raise ValueError(f"{name} must be a finite time (s) or None, got {v!r}")
    if start is not None and end is not None and not end >= start:
        raise ValueError(f"end ({end}) must not be before start ({start})")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 0 <= samples <= 16:
        raise ValueError(f"samples must be a whole number in 0..16, got {samples!r}")
    for name, v in (("azimuth", azimuth), ("distance", distance)):
        if v is not None and not (_number(v) and (name != "distance" or v > 0)):
            raise ValueError(f"{name} must be a finite number{' > 0' if name == 'distance' else ''} or None, "
                             f"got {v!r}")
    if not _number(elevation):
        raise ValueError(f"elevation must be a finite number (deg), got {elevation!r}")
    for name, v in (("grf_scale", grf_scale), ("push_scale", push_scale)):
        if not (_number(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0 (m per N), got {v!r}")
    if path is not None:
        path = Path(path)
        if path.suffix.lower() not in (".mp4", ".gif"):
            raise ValueError(f"path must end in .mp4 or .gif, got {str(path)!r}")
        if not path.parent.is_dir():
            raise ValueError(f"path: folder {path.parent} does not exist")


def _number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating)) and bool(np.isfinite(v))


def render_frames(recordings, *, layout: str = "side", view: str = "side", width: int = 640, height: int = 480,
                  fps: float = 30.0, start: float | None = None, end: float | None = None, grf: bool = False,
                  pushes: bool = True, labels: Sequence[str] | None = None, azimuth: float | None = None,
                  elevation: float = -12.0, distance: float | None = None, shadows: bool = True,
                  samples: int = 0, grf_scale: float = 0.0015, push_scale: float = 0.004,
                  overlay_text: bool = True) -> Iterator[np.ndarray]:
    """The frames of a picture of one or more recordings, at the same instants for all.

    Args:
        recordings: a ``locotest.Recording`` or a list of them (any engine's, live or loaded).
        layout: ``"side"``: each recording in a panel of its own, side by side (a grid past three);
            ``"overlay"``: all in one scene, one colour each.
        view: ``"side"`` (from the character's left), ``"front"`` or ``"free"`` (``azimuth``, ``elevation``);
            the camera follows the pelvis.
        width, height: size of the whole frame in pixels (even, for H.264).
        fps: frames per second of video; the instants are ``start + k / fps``.
        start, end: the span in simulated seconds (default: all that was recorded).
        grf: draw the ground reaction force on each foot as a green arrow beside it (``grf_scale`` m per N): its
            mean over the frame's interval, 1 / ``fps`` (``locotest.scene.Sampler``).
        pushes: draw each push as a red arrow ending at the pushed body (``push_scale`` m per N).
        labels: one caption per recording (default its engine's name).
        samples: multisampling (0 is fastest on a software rasteriser; 4 is smoother).

    Returns:
        An iterator of (height, width, 3) uint8 RGB frames. Every setting is checked at the call, before a
        frame is drawn (:func:`check_options`).

    Raises:
        ValueError: an unknown layout or view, a bad size, fps or span, a recording without frames.
    """
    recs = check_recordings(recordings)
    check_options(layout=layout, view=view, width=width, height=height, fps=fps, start=start, end=end,
                  samples=samples, azimuth=azimuth, elevation=elevation, distance=distance, grf_scale=grf_scale,
                  push_scale=push_scale)
    if labels is not None and len(labels) != len(recs):
        raise ValueError(f"labels: got {len(labels)} for {len(recs)} recordings")
    labels = [r.engine for r in recs] if labels is None else [str(x) for x in labels]
    times = instants(recs, fps, start, end)
    return _frames(recs, times, labels, layout=layout, view=view, width=width, height=height, grf=grf,
                   pushes=pushes, azimuth=azimuth, elevation=elevation, distance=distance, shadows=shadows,
                   samples=samples, grf_scale=grf_scale, push_scale=push_scale, overlay_text=overlay_text, fps=fps)


def _frames(recs, times, labels, *, layout, view, width, height, grf, pushes, azimuth, elevation, distance, shadows,
            samples, grf_scale, push_scale, overlay_text, fps) -> Iterator[np.ndarray]:
    # the frames of render_frames, which has checked their settings
    # each frame's ground-force arrows: the mean force over the frame's interval
    samplers = [Sampler(r, grf_window=1.0 / fps) for r in recs]
    colours = [colour(i) for i in range(len(recs))]
    kw = dict(view=view, azimuth=azimuth, elevation=elevation, distance=distance, shadows=shadows, samples=samples)
    if layout == "overlay":
        cols, rows = 1, 1
        panels = [_Panel(recs, samplers, colours, width, height, **kw)]
        captions = [None]
    else:
        cols, rows = _grid(len(recs))
        pw, ph = width // cols, height // rows
        panels = [_Panel([r], [s], [c], pw, ph, **kw) for r, s, c in zip(recs, samplers, colours)]
        captions = labels
    pw, ph = width // cols, height // rows
    from PIL import Image, ImageDraw
    font = _font(max(10, min(pw, ph) // 22))
    try:
        for t in times:
            canvas = np.full((height, width, 3), 235, np.uint8)
            for k, panel in enumerate(panels):
                img = panel.render(float(t), grf, pushes, grf_scale, push_scale)
                r, c = divmod(k, cols)
                canvas[r * ph:(r + 1) * ph, c * pw:(c + 1) * pw] = img
            if overlay_text:
                im = Image.fromarray(canvas)
                draw = ImageDraw.Draw(im)
                for k, panel in enumerate(panels):
                    r, c = divmod(k, cols)
                    x, y = c * pw + 6, r * ph + 4
                    steps = [s.at(float(t)).cycle for s in panel.samplers]
                    if captions[k] is None:
                        head = f"t = {t:6.2f} s"
                        draw.text((x, y), head, fill=(20, 20, 20), font=font)
                        for j, (lab, st) in enumerate(zip(labels, steps)):
                            rgb = tuple(int(255 * v * 0.8) for v in colours[j])
                            draw.text((x, y + (j + 1) * font.size * 1.2), f"{lab}: step {st}", fill=rgb, font=font)
                    else:
                        rgb = tuple(int(255 * v * 0.8) for v in colours[k])
                        draw.text((x, y), captions[k], fill=rgb, font=font)
                        draw.text((x, y + font.size * 1.2), f"t = {t:5.2f} s  step {steps[0]}", fill=(20, 20, 20),
                                  font=font)
                canvas = np.asarray(im)
            yield canvas
    finally:
        for p in panels:
            p.close()


class Video:
    """A rendered video file: its path, frame count, size and rate; shows itself inline in Jupyter."""

    def __init__(self, path: Path, frames: int, width: int, height: int, fps: float, data: bytes | None = None):
        self.path, self.frames, self.width, self.height, self.fps = path, frames, width, height, fps
        self._data = data

    @property
    def duration(self) -> float:
        return self.frames / self.fps

    def data(self) -> bytes:
        return self._data if self._data is not None else Path(self.path).read_bytes()

    def _repr_html_(self) -> str:
        b64 = base64.b64encode(self.data()).decode("ascii")
        if str(self.path).endswith(".gif"):
            return f'<img src="data:image/gif;base64,{b64}" width="{self.width}"/>'
        return (f'<video controls loop autoplay muted width="{self.width}" height="{self.height}">'
                f'<source src="data:video/mp4;base64,{b64}" type="video/mp4"/></video>')

    def __repr__(self) -> str:
        where = self.path if self._data is None else "in memory"
        return f"Video({where}, {self.frames} frames, {self.width}x{self.height}, {self.fps:g} fps)"


def _ffmpeg() -> str:
    try:
        import imageio_ffmpeg
    except ImportError as e:
        raise ImportError("writing videos needs imageio-ffmpeg: pip install 'locotest[viz]'") from e
    return imageio_ffmpeg.get_ffmpeg_exe()


def _write_mp4(frames: Iterator[np.ndarray], path: Path, width: int, height: int, fps: float) -> int:
    import imageio_ffmpeg
    _ffmpeg()
    frames = iter(frames)
    # the first frame is drawn before ffmpeg starts: a picture that fails at once opens no file
    first = next(frames)
    w = imageio_ffmpeg.write_frames(str(path), (width, height), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                    quality=None, macro_block_size=2, ffmpeg_log_level="error",
                                    output_params=["-crf", "20", "-preset", "fast", "-movflags", "+faststart"])
    w.send(None)
    n = 0
    try:
        for f in itertools.chain([first], frames):
            w.send(np.ascontiguousarray(f))
            n += 1
    finally:
        w.close()
    return n


def _write_gif(frames: Iterator[np.ndarray], path: Path, width: int, height: int, fps: float) -> int:
    # one palette for the whole clip, and only changed rectangles per frame: small files
    cmd = [_ffmpeg(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
           "-r", f"{fps:g}", "-i", "-", "-filter_complex",
           "[0:v]split[a][b];[a]palettegen=max_colors=128:stats_mode=diff[p];"
           "[b][p]paletteuse=dither=bayer:bayer_scale=4:diff_mode=rectangle", "-loop", "0", str(path)]
    frames = iter(frames)
    first = next(frames)  # drawn before ffmpeg starts, as for an MP4
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    n, drawn = 0, False
    try:
        for f in itertools.chain([first], frames):
            proc.stdin.write(np.ascontiguousarray(f).tobytes())
            n += 1
        drawn = True
    finally:
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace")
        # ffmpeg's complaint about a picture that failed part way would hide why it failed
        if proc.wait() != 0 and drawn:
            raise RuntimeError(f"ffmpeg could not write {path}: {err.strip()}")
    return n


def render_video(recordings, path=None, *, fps: float = 30.0, width: int = 640, height: int = 480,
                 progress: bool = False, **kwargs) -> Video:
    """Renders recordings to an H.264 MP4 or a GIF (by the suffix of ``path``).

    Args:
        recordings: a ``locotest.Recording`` or a list of them.
        path: ``.mp4`` or ``.gif`` file to write; None renders an MP4 into memory (for Jupyter).
        fps, width, height: the video's rate and size.
        progress: a tqdm bar over the frames.
        **kwargs: the picture's settings, as ``render_frames`` takes them (layout, view, start, end, grf,
            pushes, labels, azimuth, elevation, distance, shadows, samples).

    Returns:
        A ``Video`` (path, frames, width, height, fps, duration).
    """
    # every setting is checked here, before a frame is drawn or a file opened
    check_options(path=path, width=width, height=height, fps=fps, **kwargs)
    recs = check_recordings(recordings)
    frames = render_frames(recs, fps=fps, width=width, height=height, **kwargs)
    if progress:
        from tqdm.auto import tqdm
        n = len(instants(recs, fps, kwargs.get("start"), kwargs.get("end")))
        frames = tqdm(frames, total=n, unit="frame", desc="render")
    tmp = tempfile.TemporaryDirectory() if path is None else None
    if path is None:
        target = Path(tmp.name) / "video.mp4"
    else:
        path = Path(path)
        # written beside its place and moved there once whole: a render that fails leaves neither a partial
        # file nor a changed old one
        target = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        if target.suffix.lower() == ".gif":
            n = _write_gif(frames, target, width, height, fps)
        else:
            n = _write_mp4(frames, target, width, height, fps)
        data = target.read_bytes() if tmp is not None else None
        if path is not None:
            os.replace(target, path)
    finally:
        if tmp is not None:
            tmp.cleanup()
        elif target.exists():
            target.unlink()
    return Video(path if path is not None else Path("video.mp4"), n, width, height, fps, data=data)


# Recording.video renders with this module (the recording layer sits below it and does not import it)
_recording.register_video_renderer(render_video)
