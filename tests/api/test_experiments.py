"""Experiments: the sweep runner's cache, the dt search, the tables' shapes, the command line."""
import subprocess
import sys

import numpy as np
import pytest

from locotest import experiments as ex


def test_sweep_caches_and_resumes(tmp_path):
    sweep = ex.Sweep(cache_dir=tmp_path, processes=1, progress=False)
    cfgs = [ex.walk_config("ode", "instant", s, seconds=0.5) for s in ("normal", "happy")]
    first = sweep.run(ex.run_walk, cfgs)
    files = sorted((tmp_path / "run_walk").glob("*.pkl"))
    assert len(files) == 2
    again = sweep.run(ex.run_walk, cfgs)
    for a, b in zip(first, again):
        assert np.array_equal(a["recording"]["com_root"], b["recording"]["com_root"])
        assert a["wall_seconds"] == b["wall_seconds"]  # read back, not recomputed
    files[0].unlink()
    resumed = sweep.run(ex.run_walk, cfgs)
    assert sum(r["wall_seconds"] != f["wall_seconds"] for r, f in zip(resumed, first)) == 1


def test_cache_key_covers_the_whole_configuration():
    a = ex.walk_config("ode", "instant", "normal", 1.0)
    b = ex.walk_config("ode", "instant", "normal", 1.0, options={"erp": 0.3})
    c = ex.walk_config("ode", "instant", "normal", 1.0, dt=0.001)
    keys = {ex.runner.job_key("f", j) for j in (a, b, c)}
    assert len(keys) == 3


def test_bound_search_finds_a_threshold(monkeypatch):
    threshold = 0.0033
    monkeypatch.setattr(ex, "_probe", lambda cfg, ref, bound, within, compare: cfg["dt"] <= threshold)
    monkeypatch.setattr(ex, "run_walk", lambda cfg: None)
    job = dict(walk=ex.walk_config("ode"), bound="stable", dt0=0.0005, dt_max=0.032, resolution=0.0001,
               reference_dt=0.0005)
    r = ex.search_bound(job)
    assert threshold - 0.0001 <= r["bound_dt"] <= threshold
    # doubling brackets it: 0.5, 1, 2, 4 ms, then bisection
    assert [p[0] for p in r["probes"][:4]] == [0.0005, 0.001, 0.002, 0.004]


def test_walk_result_reports_a_fall_not_an_error():
    r = ex.run_walk(ex.walk_config("ode", "bipv3", "jump", seconds=5.0))
    assert r["fell"] and not r["diverged"]
    assert 2.0 < r["fall_time"] < 4.0


def test_walk_result_reports_a_blow_up():
    # the original's instant blows up at 10 ms too
    r = ex.run_walk(ex.walk_config("ode", "instant", "normal", seconds=3.0, dt=0.01, stop_on_fall=False))
    assert r["diverged"] and "diverged" in r["error"]


def test_one_walk_job_builds_a_generated_character_as_its_file_walks(tmp_path):
    # make_character's parameters in the job walk bit for bit as the file they write, scaled gains alike
    import locotest
    params = dict(height=1.4, thigh=1.15, shin=1.15)
    spec = locotest.make_character(tmp_path / "c.json", name="proportions", **params)
    kw = dict(seconds=1.5, gain_rule="editor")
    generated = ex.run_walk(ex.walk_config("ode", params, "normal", **kw))
    from_file = ex.run_walk(ex.walk_config("ode", str(tmp_path / "c.json"), "normal", **kw))
    for k in ex.jobs.KEPT:
        assert np.array_equal(generated["recording"][k], from_file["recording"][k]), k
    assert generated["generated"] == dict(height=spec["height"], mass=sum(b["mass"] for b in spec["bodies"]))
    assert "generated" not in from_file


def test_one_walk_job_walks_on_terrain_as_a_world_built_on_it():
    import locotest
    from locotest import terrain as T
    stairs = dict(steps=2, rise=0.1, run=0.3, distance=0.5)
    r = ex.run_walk(ex.walk_config("ode", "instant", "normal", 2.5, params=dict(step_height=0.1),
                                   terrain=dict(kind="staircase", params=stairs)))
    w = locotest.World("ode", terrain=T.staircase(**stairs))
    c = w.add_character("instant", controller="normal")
    w.controller(c).step_height = 0.1
    rec = w.record(c, hz=30.0)
    w.run(2.5, stop_on_fall=True)
    assert np.array_equal(r["recording"]["com_world"], rec.com_world)
    assert r["terrain_under_root"] == w.terrain_height(r["root_end"][0], r["root_end"][2])
    assert 0.0 <= r["highest_stood"] <= 0.2 + 1e-12
    with pytest.raises(ValueError, match="terrain kind"):
        ex.walk_config(terrain=dict(kind="ramp", params={}))


def test_a_walk_job_keeps_its_terrain_adaptation_only_when_it_is_on():
    # "off" leaves the job as it was before the setting existed, so that its cached result keeps its key
    assert "terrain_adaptation" not in ex.walk_config("ode")
    assert ex.walk_config("ode", terrain_adaptation="off") == ex.walk_config("ode")
    assert ex.walk_config("ode", terrain_adaptation="full")["terrain_adaptation"] == "full"
    with pytest.raises(ValueError, match="unknown terrain_adaptation 'on'; expected one of: off, swing, full"):
        ex.walk_config("ode", terrain_adaptation="on")
    for kind in ("rough", "single_step", "stepping_stones"):
        assert ex.walk_config(terrain=dict(kind=kind, params={}))["terrain"]["kind"] == kind


def test_a_walk_job_registers_its_engine_from_where_it_comes(tmp_path):
    # a fresh worker process knows only the job: the engine written in Python registers itself from its file
    pytest.importorskip("mujoco")
    import locotest
    from pathlib import Path
    example = Path(__file__).resolve().parents[2] / "examples" / "python_engine" / "mujoco_python.py"
    source = dict(python=str(example), register="register_mujoco_python")
    name = "scratch-mujoco-python-job"
    try:
        r = ex.run_walk(ex.walk_config(name, "instant", "normal", 0.5, engine_source=source))
        assert name in locotest.engines() and r["physics_steps"] == 1000 and not r["fell"]
    finally:
        locotest.unregister_engine(name)
    for bad, what in ((dict(python=str(example)), "register"), (dict(plugin="a", python="b"), "'plugin' or 'python'"),
                      (dict(python=str(tmp_path / "none.py"), register="f"), "no Python file")):
        with pytest.raises(ValueError, match=what):
            ex.jobs.load_engine_source(name, bad)


def test_push_table_has_feet_and_all_links():
    t = ex.push_recovery("instant", ["ode"], sweep=ex.Sweep(cache_dir=None, processes=1, progress=False))
    assert list(t.columns[-4:]) == ["d_after_feet", "d_later_feet", "d_after_all", "d_later_all"]
    assert t.loc[0, "recovers"]
    assert t.loc[0, "d_later_all"] < t.loc[0, "d_after_all"]


@pytest.mark.parametrize("command", ["walk", "compare", "stability", "push", "bench", "report", "make-character",
                                     "proportions", "robustness", "sensitivity", "terrain", "video", "view", "export"])
def test_cli_help(command):
    out = subprocess.run([sys.executable, "-m", "locotest.cli", command, "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    assert "usage: locotest " + command in out.stdout


def test_cli_walk_prints_a_summary(tmp_path):
    out = subprocess.run([sys.executable, "-m", "locotest.cli", "walk", "--seconds", "3", "--quiet",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "did not fall" in out.stdout and "mean speed" in out.stdout
    assert list(tmp_path.glob("*.png"))


def test_cli_rejects_an_unknown_engine():
    out = subprocess.run([sys.executable, "-m", "locotest.cli", "compare", "--engines", "havok"],
                         capture_output=True, text=True)
    assert out.returncode != 0 and "unknown engine" in out.stderr


def test_cache_key_covers_the_python_sources(tmp_path, monkeypatch):
    # a change to run_walk or the analysis must not reuse a stale cached result
    from locotest.experiments import runner

    copy = tmp_path / "locotest"
    (copy / "experiments").mkdir(parents=True)
    for f in runner.python_sources():
        if f.parent.name in ("locotest", "experiments"):
            dest = copy / f.relative_to(runner.PACKAGE_DIR)
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_bytes(f.read_bytes())
    monkeypatch.setattr(runner, "PACKAGE_DIR", copy)
    job = ex.walk_config("ode", "instant", "normal", 1.0)
    before = runner.job_key("f", job)
    assert runner.job_key("f", job) == before
    jobs_py = copy / "experiments" / "jobs.py"
    jobs_py.write_bytes(jobs_py.read_bytes() + b"\n# an edit\n")
    assert runner.job_key("f", job) != before, "editing a Python source must change the cache key"


def test_cache_key_covers_the_engine_libraries(monkeypatch):
    # moving the MuJoCo pin changes the mujoco walks without touching C++: its cached results must not be reused
    from locotest.experiments import runner

    job = ex.walk_config("mujoco", "instant", "normal", 1.0)
    before = runner.job_key("f", job)
    info = dict(runner._core.build_info())
    info["libraries"] = {**info["libraries"], "mujoco": "MuJoCo 0.0.0"}
    monkeypatch.setattr(runner._core, "build_info", lambda: info)
    assert runner.job_key("f", job) != before, "another engine library must change the cache key"
