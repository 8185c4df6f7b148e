"""Videos: a rendered file has the frame count, size and duration asked for (read back by ffmpeg's probe),
its frames are not blank, the character moves between them, each engine of a side-by-side video is in its
panel in its colour, and a saved recording renders like the live one."""
from functools import lru_cache

import imageio_ffmpeg
import numpy as np
import pytest

import locotest
from locotest import render
from locotest.scene import colour


@lru_cache(maxsize=None)
def walk(engine: str, seconds: float = 1.5):
    w = locotest.World(engine)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(0.5)
    w.push(c, "torso", force=(100, 0, -150), duration=0.3)
    w.run(seconds - 0.5)
    return rec


def read_back(path):
    """(frames (n, h, w, 3), probe meta, frame count and seconds by ffmpeg)."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = np.array([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader])
    return frames, meta, imageio_ffmpeg.count_frames_and_secs(str(path))


def colour_mask(img, rgb):
    """Pixels whose hue is the recording's: the colour's dominant channel leads as in the palette."""
    img = img.astype(float)
    c = np.asarray(rgb)
    want = c / c.sum()
    got = img / np.maximum(img.sum(axis=-1, keepdims=True), 1)
    return (np.abs(got - want).sum(axis=-1) < 0.12) & (img.max(axis=-1) > 60)


# every engine's recording renders
@pytest.mark.parametrize("engine", locotest.engines())
def test_mp4_has_the_frames_size_and_duration_asked_for(engine, tmp_path):
    rec = walk(engine)
    path = tmp_path / f"{engine}.mp4"
    v = render.render_video(rec, path, width=320, height=240, fps=20, start=0.0, end=1.5, grf=True)
    assert v.frames == 30 and v.duration == pytest.approx(1.5)
    frames, meta, (count, secs) = read_back(path)
    assert meta["codec"] == "h264"
    assert meta["size"] == (320, 240)
    assert meta["fps"] == pytest.approx(20)
    assert count == 30 and len(frames) == 30
    assert secs == pytest.approx(1.5, abs=0.06)
    # not blank: the character's colour is there in every frame, and the picture has contrast
    mask = np.array([colour_mask(f, colour(0)) for f in frames])
    assert mask.sum(axis=(1, 2)).min() > 300, f"{engine}: the character is missing from a frame"
    assert frames.std(axis=(1, 2, 3)).min() > 10
    # the character moves: its pixels change place from the first frame to the last (the camera tracks the
    # pelvis, so the limbs do the moving), and consecutive frames differ
    assert (mask[0] ^ mask[-1]).sum() > 200
    diffs = np.abs(np.diff(frames.astype(int), axis=0)).mean(axis=(1, 2, 3))
    assert (diffs > 0.2).mean() > 0.8


def test_side_by_side_puts_each_engine_in_its_panel_in_its_colour(tmp_path):
    # four engines in a 2 x 2 grid: panels large enough that each character's colour is well apart from the
    # shading of the others' (with seven panels of 213 x 160 the sixth and seventh colours near the ground's)
    engines = locotest.engines()[:4]
    recs = [walk(e) for e in engines]
    path = tmp_path / "all.mp4"
    render.render_video(recs, path, width=640, height=480, fps=10, start=0.2, end=0.6)
    frames, meta, (count, _) = read_back(path)
    assert count == 4 and meta["size"] == (640, 480)
    cols, rows = render._grid(len(recs))
    pw, ph = 640 // cols, 480 // rows
    img = frames[-1]
    for k, e in enumerate(engines):
        r, c = divmod(k, cols)
        panel = img[r * ph:(r + 1) * ph, c * pw:(c + 1) * pw]
        mine = colour_mask(panel, colour(k)).sum()
        assert mine > 100, f"{e}: its colour is not in its panel"
        for j in range(len(engines)):
            if j != k:
                assert colour_mask(panel, colour(j)).sum() < mine / 5, f"{engines[j]}'s colour in {e}'s panel"


def test_overlay_draws_both_colours_in_one_scene():
    recs = [walk("ode"), walk(locotest.engines()[-1] if locotest.engines()[-1] != "ode" else "bullet")]
    (img,) = list(render.render_frames(recs, layout="overlay", view="front", width=320, height=240, fps=10,
                                       start=1.0, end=1.1))
    assert colour_mask(img, colour(0)).sum() > 100 and colour_mask(img, colour(1)).sum() > 100


def test_gif_has_the_frames_asked_for(tmp_path):
    path = tmp_path / "walk.gif"
    v = render.render_video(walk("ode"), path, width=160, height=120, fps=10, start=0.0, end=1.0)
    assert path.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    frames, meta, (count, _) = read_back(path)
    assert v.frames == 10 and count == 10 and meta["size"] == (160, 120)
    assert colour_mask(frames[5], colour(0)).sum() > 30


def test_a_saved_recording_renders_like_the_live_one(tmp_path):
    rec = walk("ode")
    back = locotest.load_recording(rec.save(tmp_path / "walk.npz"))
    kw = dict(width=160, height=120, fps=10, start=0.5, end=0.8, pushes=True)
    a = np.array(list(render.render_frames(rec, **kw)))
    b = np.array(list(render.render_frames(back, **kw)))
    np.testing.assert_array_equal(a, b)


def test_push_arrow_is_drawn_while_the_push_acts():
    rec = walk("ode")
    kw = dict(width=320, height=240, fps=10, view="front")
    during = next(render.render_frames(rec, start=0.6, end=0.7, pushes=True, **kw))
    hidden = next(render.render_frames(rec, start=0.6, end=0.7, pushes=False, **kw))
    red = lambda im: ((im[..., 0] > 150) & (im[..., 1] < 60) & (im[..., 2] < 60)).sum()
    assert red(during) > 50 + red(hidden)


def test_jupyter_shows_a_recording_as_a_video():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(0.4)
    bundle = rec._repr_mimebundle_()
    assert bundle["text/html"].startswith("<video") and "data:video/mp4;base64," in bundle["text/html"]
    assert "Recording(instant on ode" in bundle["text/plain"]


def test_bad_arguments_name_the_problem(tmp_path):
    rec = walk("ode")
    with pytest.raises(ValueError, match="layout must be one of side, overlay, got 'grid'"):
        next(render.render_frames(rec, layout="grid"))
    with pytest.raises(ValueError, match="view must be one of side, front, free"):
        next(render.render_frames(rec, view="top"))
    with pytest.raises(ValueError, match="width must be an even number"):
        next(render.render_frames(rec, width=321))
    with pytest.raises(ValueError, match="fps must be a number > 0"):
        next(render.render_frames(rec, fps=0))
    with pytest.raises(ValueError, match="path must end in .mp4 or .gif"):
        render.render_video(rec, tmp_path / "walk.avi")
    with pytest.raises(TypeError, match="expected a locotest.Recording"):
        render.render_video([rec, "x"], tmp_path / "a.mp4")
    w = locotest.World("ode")
    empty = w.record(w.add_character("instant"), hz=30)
    w.step(0)
    if len(empty) == 0:
        with pytest.raises(ValueError, match="has no frames"):
            render.render_video(empty, tmp_path / "a.mp4")


def test_the_docs_example_runs_as_written(tmp_path, monkeypatch):
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "docs" / "visualisation.md").read_text()
    block = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "<docs/visualisation.md>", "exec"), {"__name__": "__doc_block__"})
    assert imageio_ffmpeg.count_frames_and_secs("out/two.mp4")[0] == 181
    assert locotest.load_recording("out/ode.npz").engine == "ode"


def test_locotest_video_writes_what_it_says(tmp_path, capsys):
    from locotest.cli import main
    saved = walk("ode").save(tmp_path / "ode.npz")
    out = tmp_path / "v.mp4"
    main(["video", str(saved), "--out", str(out), "--width", "160", "--height", "120", "--fps", "10",
          "--start", "0", "--end", "1", "--quiet", "--grf"])
    assert "video: " in capsys.readouterr().out
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 10


# -- terrain -----------------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def stairs_walk():
    """The last 0.3 s of the approach to a staircase 1 m ahead (a short recording: the Jupyter view renders all
    of it)."""
    from locotest import terrain
    w = locotest.World("ode", terrain=terrain.staircase(distance=1.0))
    c = w.add_character("instant", controller="normal")
    w.run(1.2)
    rec = w.record(c, hz=30)
    w.run(0.3)
    return rec


def terrain_mask(img):
    """Pixels of the terrain's hue (sandstone: close to it, nearer than the grey ground or any recording's)."""
    from locotest.scene import TERRAIN_RGB
    img = img.astype(float)
    want = np.asarray(TERRAIN_RGB) / sum(TERRAIN_RGB)
    got = img / np.maximum(img.sum(axis=-1, keepdims=True), 1)
    return (np.abs(got - want).sum(axis=-1) < 0.05) & (img.max(axis=-1) > 60)


def test_a_staircase_walk_shows_the_steps_where_they_are(tmp_path):
    rec = stairs_walk()
    back = locotest.load_recording(rec.save(tmp_path / "stairs.npz"))
    flat = locotest.load_recording(tmp_path / "stairs.npz")
    flat.terrain = None  # the same poses over flat ground: what a file without its terrain would show
    kw = dict(width=320, height=240, fps=10, start=1.3, end=1.4)
    frames = {}
    for name, r in (("live", rec), ("loaded", back), ("flat", flat)):
        render.render_video(r, tmp_path / f"{name}.mp4", **kw)
        frames[name] = read_back(tmp_path / f"{name}.mp4")[0][0]
    steps = terrain_mask(frames["live"])
    assert steps.mean() > 0.03, f"the steps are missing ({steps.mean():.4f} of the frame in their colour)"
    assert terrain_mask(frames["flat"]).mean() < 0.002
    # ahead of the character (the side view walks left to right) and below the horizon
    ys, xs = np.nonzero(steps)
    _, cx = np.nonzero(colour_mask(frames["live"], colour(0)))
    assert np.median(xs) > np.median(cx) and np.median(ys) > 0.5 * steps.shape[0]
    # the region differs from the flat-ground render of the same poses, and a loaded file draws it the same
    diff = np.abs(frames["live"].astype(int) - frames["flat"].astype(int)).max(axis=-1)
    assert np.mean(diff[steps] > 30) > 0.9
    assert np.mean(terrain_mask(frames["loaded"]) == steps) > 0.995
    # Jupyter's inline video of it as well
    import base64
    import re
    html = rec._repr_mimebundle_()["text/html"]
    (tmp_path / "inline.mp4").write_bytes(base64.b64decode(re.search(r"base64,([^\"]+)", html).group(1)))
    inline = read_back(tmp_path / "inline.mp4")[0]
    assert terrain_mask(inline[-1]).mean() > 0.03
