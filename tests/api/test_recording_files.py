"""Recording files (docs/visualisation.md#recording-files): ``locotest.load_recording`` refuses every malformed
file with a ValueError naming the file and the field, never unpickles, and a file it accepts is one every
consumer (exports, video, viewer, analysis, the command line) takes without a traceback."""
import io
import json
import xml.etree.ElementTree as ET
from functools import lru_cache

import mujoco
import numpy as np
import pytest

import locotest
from locotest import analysis, export, gait, recording_file, render, scene

@lru_cache(maxsize=None)
def _base():
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(0.5)
    w.push(c, "torso", force=(80.0, 0.0, -60.0), duration=0.2)
    w.run(1.5)
    return rec


@pytest.fixture
def saved(tmp_path):
    return _base().save(tmp_path / "walk.npz")


def parts(path):
    """(arrays, meta) of a saved file, read with numpy as any user would."""
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    return data, json.loads(str(data.pop("meta")))


def write(path, arrays, meta):
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    return path


def refused(path, field, match=""):
    with pytest.raises(ValueError) as e:
        locotest.load_recording(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: "), msg
    assert field in msg and match in msg, msg
    return msg


# -- files that are not NPZ files ----------------------------------------------------------------------------

def test_a_truncated_file(saved):
    data = saved.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 30):
        saved.write_bytes(data[:cut])
        refused(saved, "not", "")


def test_an_empty_file(tmp_path):
    p = tmp_path / "empty.npz"
    p.write_bytes(b"")
    refused(p, "not an NPZ file", "empty")


def test_a_npy_renamed_npz(tmp_path):
    p = tmp_path / "array.npz"
    with open(p, "wb") as f:
        np.save(f, np.zeros(10))
    refused(p, "not an NPZ file")


def test_random_bytes(tmp_path):
    p = tmp_path / "noise.npz"
    p.write_bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    msg = refused(p, "not an NPZ file")
    assert "allow_pickle" not in msg


def test_a_zip_of_other_things(tmp_path):
    import zipfile
    p = tmp_path / "other.npz"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("readme.txt", "hello")
    refused(p, "not an NPZ file", "readme.txt")


# -- meta ----------------------------------------------------------------------------------------------------

def test_meta_a_json_list(saved):
    data, meta = parts(saved)
    write(saved, data, [meta])
    refused(saved, "meta", "expected a JSON object, got list")


def test_meta_without_body_names(saved):
    data, meta = parts(saved)
    del meta["body_names"]
    write(saved, data, meta)
    refused(saved, "meta", "missing field(s) body_names")


@pytest.mark.parametrize("hz", [-5, 0, float("nan"), 2000.5, 10 ** 400, "30", True, None])
def test_hz_out_of_its_range(saved, hz):
    data, meta = parts(saved)
    meta["hz"] = hz
    np.savez(saved, meta=np.array(json.dumps(meta, allow_nan=True)), **data)
    refused(saved, "meta.hz" if not isinstance(hz, float) or hz == hz else "meta")


def test_hz_up_to_one_frame_a_step(saved):
    data, meta = parts(saved)
    meta["hz"] = 1.0 / meta["dt"]
    write(saved, data, meta)
    assert locotest.load_recording(saved).hz == 2000.0
    meta["dt"] = 0.2
    write(saved, data, meta)
    refused(saved, "meta.dt", "outside (0, 0.1]")


def test_meta_numbers_must_be_finite(saved):
    data, meta = parts(saved)
    text = json.dumps(meta).replace('"start_time": 0.0', '"start_time": 1e999')
    np.savez(saved, meta=np.array(text), **data)
    refused(saved, "meta.start_time", "not a finite number")
    text = json.dumps(meta).replace('"start_time": 0.0', '"start_time": NaN')
    np.savez(saved, meta=np.array(text), **data)
    refused(saved, "meta", "not JSON (NaN is not a JSON number)")


def test_meta_nested_too_deep_or_too_long(saved, monkeypatch):
    data, meta = parts(saved)
    meta["pushes"] = json.loads("[" * 40 + "]" * 40)
    write(saved, data, meta)
    refused(saved, "meta.pushes", "nested deeper than 32")
    np.savez(saved, meta=np.array('{"a": ' + "[" * 100_000 + "]" * 100_000 + "}"), **data)
    refused(saved, "meta", "not JSON")
    data, meta = parts(_base().save(saved))
    monkeypatch.setattr(recording_file, "MAX_META_CHARS", 1000)
    refused(saved, "meta", "more than the 1000 a recording may hold")


def test_meta_unknown_fields_are_refused_and_terrain_and_gravity_tolerated(saved):
    data, meta = parts(saved)
    stairs = locotest.terrain.Terrain([locotest.terrain.staircase()])
    write(saved, data, {**meta, "terrain": stairs.to_dict(), "gravity": [0.0, -9.81, 0.0]})
    rec = locotest.load_recording(saved)
    assert len(rec) == len(_base())
    assert rec.terrain.to_dict() == stairs.to_dict() and rec.gravity == [0.0, -9.81, 0.0]
    write(saved, data, {**meta, "terrain": {"boxes": []}})
    refused(saved, "meta.terrain", "pieces")
    for g in ([0.0, 1e300, "x"], [0.0, -9.8], "down", [True, 0.0, 0.0]):
        write(saved, data, {**meta, "gravity": g})
        refused(saved, "meta.gravity")
    write(saved, data, {**meta, "colour": "red"})
    refused(saved, "meta.colour", "unknown field")


def test_pushes_name_bodies_of_the_character(saved):
    data, meta = parts(saved)
    assert meta["pushes"] and meta["pushes"][0]["body"] == "torso"
    for bad, field in (({"body": "tail"}, "meta.pushes[0].body"), ({"force": [1, 2]}, "meta.pushes[0].force"),
                       ({"duration": 0}, "meta.pushes[0].duration"), ({"start": -1}, "meta.pushes[0].start")):
        write(saved, data, {**meta, "pushes": [{**meta["pushes"][0], **bad}]})
        refused(saved, field)


def test_names_and_height_agree_with_the_model(saved):
    data, meta = parts(saved)
    write(saved, data, {**meta, "body_names": meta["body_names"][::-1]})
    refused(saved, "meta.body_names", "not the model's")
    write(saved, data, {**meta, "height": meta["height"] * 2})
    refused(saved, "meta.height", "the model's height")
    write(saved, data, {**meta, "character_name": "someone"})
    refused(saved, "meta.character_name")


# -- the model -----------------------------------------------------------------------------------------------

def test_an_empty_model(saved):
    data, meta = parts(saved)
    write(saved, data, {**meta, "model": {}})
    refused(saved, "meta.model", "missing field(s) name, root, height, bodies, joints")


def test_the_model_gets_the_character_file_checks(saved):
    data, meta = parts(saved)
    model = json.loads(json.dumps(meta["model"]))
    model["bodies"][2]["mass"] = -1.0
    write(saved, data, {**meta, "model": model})
    refused(saved, "meta.model", "bodies[2].mass")
    model = json.loads(json.dumps(meta["model"]))
    model["joints"][3]["anchor_parent"][0] += 0.01
    write(saved, data, {**meta, "model": model})
    refused(saved, "meta.model", "anchors disagree")


def test_the_model_is_the_one_its_character_gives(saved):
    data, meta = parts(saved)
    model = json.loads(json.dumps(meta["model"]))
    model["bodies"][0]["is_foot"] = True
    write(saved, data, {**meta, "model": model})
    refused(saved, "meta.model.bodies[0].is_foot", "disagrees with the character")
    model = json.loads(json.dumps(meta["model"]))
    model["joints"][0]["ball_stops"][0][0] = -3.0
    write(saved, data, {**meta, "model": model})
    refused(saved, "meta.model.joints[0].ball_stops[0][0]")


# -- the arrays ----------------------------------------------------------------------------------------------

def test_nan_positions(saved):
    data, meta = parts(saved)
    data["com_world"][7, 3, 1] = np.nan
    write(saved, data, meta)
    refused(saved, "com_world", "not finite at frame 7")


@pytest.mark.parametrize("field", ["orientations", "root_orientation"])
def test_zero_quaternions(saved, field):
    data, meta = parts(saved)
    data[field][:] = 0.0
    write(saved, data, meta)
    refused(saved, field, "norm 0")


def test_quaternions_within_the_tolerance(saved):
    data, meta = parts(saved)
    data["orientations"][2, 1] *= 1 + 0.5 * recording_file.QUAT_TOLERANCE
    write(saved, data, meta)
    locotest.load_recording(saved)
    data["orientations"][2, 1] *= 1 + 2 * recording_file.QUAT_TOLERANCE
    write(saved, data, meta)
    refused(saved, "orientations", "at frame 2")


def test_time_running_backwards(saved):
    data, meta = parts(saved)
    data["time"] = data["time"][::-1].copy()
    write(saved, data, meta)
    refused(saved, "time", "not strictly increasing")
    data, meta = parts(_base().save(saved))
    data["time"][5] = data["time"][4]
    write(saved, data, meta)
    refused(saved, "time", "frame 5")


def test_times_a_world_can_reach(saved):
    data, meta = parts(saved)
    data["time"] = data["time"] * 1e300
    write(saved, data, meta)
    refused(saved, "time", "expected times in [0, 1e+12 dt = 5e+08] s")
    data["time"] = data["time"] / 1e300 - 1.0
    write(saved, data, meta)
    refused(saved, "time", "expected times in [0,")


def test_a_string_time(saved):
    data, meta = parts(saved)
    data["time"] = data["time"].astype(str)
    write(saved, data, meta)
    refused(saved, "time", "expected floating-point numbers")


@pytest.mark.parametrize("field,value", [("time", np.zeros(0)), ("grf", np.zeros((3, 2, 3))),
                                         ("stance", np.full(61, 0.5)), ("cycle", np.zeros((61, 1), np.int32))])
def test_shapes_and_dtypes_against_the_frame_count(saved, field, value):
    data, meta = parts(saved)
    assert len(data["time"]) == 61
    data[field] = value
    write(saved, data, meta)
    refused(saved, field)


def test_stance_and_cycle_values(saved):
    data, meta = parts(saved)
    data["stance"][3] = 2
    write(saved, data, meta)
    refused(saved, "stance")
    data, meta = parts(_base().save(saved))
    data["cycle"][3] = -1
    write(saved, data, meta)
    refused(saved, "cycle")


def test_unknown_and_missing_entries(saved):
    data, meta = parts(saved)
    write(saved, {**data, "extra": np.zeros(3)}, meta)
    refused(saved, "extra", "unknown entry")
    del data["grf"]
    write(saved, data, meta)
    refused(saved, "missing field(s) grf")


def test_object_arrays_are_refused_and_nothing_is_unpickled(saved, tmp_path):
    marker = tmp_path / "unpickled"

    class Trap:
        def __reduce__(self):
            return (open, (str(marker), "w"))
    data, meta = parts(saved)
    data["phase"] = np.array([Trap()], dtype=object)
    write(saved, data, meta)
    refused(saved, "phase", "nothing is unpickled")
    assert not marker.exists()
    np.savez(saved, meta=np.array(meta, dtype=object), **parts(_base().save(saved))[0])
    refused(saved, "meta", "nothing is unpickled")
    assert not marker.exists()


def test_size_limits(saved, monkeypatch):
    monkeypatch.setattr(recording_file, "MAX_FILE_BYTES", 1000)
    refused(saved, "bytes, more than the 1000")
    monkeypatch.undo()
    monkeypatch.setattr(recording_file, "MAX_ARRAY_BYTES", 10_000)
    refused(saved, "uncompressed, more than the 10000")


def test_a_header_that_promises_more_than_the_entry_holds(saved):
    # a .npy header of 10^12 frames over 61 frames of data: refused from the header, nothing allocated
    import zipfile
    data, meta = parts(saved)
    lying = io.BytesIO()
    np.lib.format.write_array_header_1_0(lying, {"descr": "<f8", "fortran_order": False, "shape": (10 ** 12,)})
    lying.write(data["heading"].tobytes())
    with zipfile.ZipFile(saved, "w") as z:
        for k, v in {**data, "meta": np.array(json.dumps(meta))}.items():
            b = io.BytesIO()
            np.save(b, v)
            z.writestr(f"{k}.npy", lying.getvalue() if k == "heading" else b.getvalue())
    refused(saved, "heading", "its header declares 8000000000000 bytes of data")


def test_a_repeated_entry(saved):
    import zipfile
    with zipfile.ZipFile(saved, "a") as z:
        b = io.BytesIO()
        np.save(b, np.zeros(61))
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zipfile warns of the duplicate name it writes
            z.writestr("phase.npy", b.getvalue())
    refused(saved, "phase", "appears twice")


# -- what is accepted is usable ------------------------------------------------------------------------------

def test_an_accepted_file_serves_every_consumer(saved, tmp_path):
    rec = locotest.load_recording(saved)
    live = _base()
    for k in locotest.Recording._FIELDS:
        np.testing.assert_array_equal(getattr(rec, k), getattr(live, k), err_msg=k)
        assert getattr(rec, k).dtype == getattr(live, k).dtype, k
    assert rec.model == live.model and rec.pushes == [
        {k: v for k, v in p.items() if k != "character"} for p in live.pushes]
    assert repr(rec) == repr(live)
    # exports: MuJoCo loads the MJCF, the URDF parses, the BVH has one frame a sample
    assert mujoco.MjModel.from_xml_string(export.model_to_mjcf(rec.model)).nbody == len(rec.body_names) + 1
    ET.fromstring(export.model_to_urdf(rec.model).split("?>", 1)[-1])
    bvh = export.recording_to_bvh(rec)
    assert f"Frames: {len(rec)}" in bvh
    assert export.joint_positions(rec).shape == (len(rec), len(rec.joint_names), 3)
    # analysis
    assert analysis.step_starts(rec).tolist() == analysis.step_starts(live).tolist()
    assert len(analysis.step_start_times(rec)) >= 2
    assert np.isfinite(analysis.mean_speed(rec, 0, 2))
    summary, live_summary = gait.summarize(rec), gait.summarize(live)
    assert summary["gait_steps"] == live_summary["gait_steps"] >= 2
    assert summary["distance_z"] == live_summary["distance_z"]
    # the video (a tiny one) and the viewer's sampler
    frames = list(render.render_frames(rec, width=64, height=48, fps=2, shadows=False, overlay_text=False))
    assert len(frames) == 5 and frames[0].shape == (48, 64, 3)
    s = scene.Sampler(rec)
    assert np.all(np.isfinite(s.at(1.0).positions))


def test_locotest_export_answers_a_bad_file_with_exit_status_2(saved, capsys):
    from locotest.cli import main
    data, meta = parts(saved)
    write(saved, data, {**meta, "model": {}})
    with pytest.raises(SystemExit) as e:
        main(["export", "--format", "mjcf", "--out", str(saved.with_suffix(".xml")), str(saved)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert str(saved) in err and "meta.model" in err and "Traceback" not in err


# -- grf_mean: written by the versions that record it; a file without it (an older one) loads -------------

def test_grf_mean_round_trips_and_is_checked(saved):
    rec = locotest.load_recording(saved)
    np.testing.assert_array_equal(rec.grf_mean, _base().grf_mean)
    data, meta = parts(saved)
    data["grf_mean"][4, 1, 2] = np.inf
    write(saved, data, meta)
    refused(saved, "grf_mean", "not finite at frame 4")
    data["grf_mean"] = np.zeros((3, 2, 3))
    write(saved, data, meta)
    refused(saved, "grf_mean", "has shape (3, 2, 3)")


def test_a_file_without_grf_mean_loads_and_draws_its_grf(saved, tmp_path):
    data, meta = parts(saved)
    del data["grf_mean"]
    write(saved, data, meta)
    rec = locotest.load_recording(saved)
    assert rec.grf_mean is None
    # drawn as before: the frames' grf, interpolated between them
    t = 0.5 * (rec.time[3] + rec.time[4])
    np.testing.assert_allclose(scene.Sampler(rec).at(t).grf, 0.5 * (rec.grf[3] + rec.grf[4]), atol=1e-9)
    again = locotest.load_recording(rec.save(tmp_path / "again.npz"))
    assert again.grf_mean is None
    np.testing.assert_array_equal(again.grf, rec.grf)
