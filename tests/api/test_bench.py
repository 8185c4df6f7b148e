"""The benchmark's machinery (not its timings): it runs, its bare floor replays the same motion, and the
performance issues' targets (benchmarks/targets.py) read the rows it measured."""
import json
import shutil

import pytest
from helpers import load_tool

import locotest
from locotest import bench
from locotest.report import bench as bench_text


def test_a_small_bench_run_writes_rows_and_targets(tmp_path, capsys):
    from locotest.cli import main

    out = tmp_path / "bench.json"
    main(["bench", "--engines", "ode", "--characters", "1,2", "--threads", "1,2", "--steps", "100",
          "--repeats", "2", "--json", str(out), "--markdown", str(tmp_path / "bench.md")])
    result = json.loads(out.read_text())
    rows = {(r["characters"], r["threads"]): r for r in result["rows"]}
    assert set(rows) == {(1, 1), (1, 2), (2, 1), (2, 2)}
    for r in rows.values():
        assert r["same_motion"], "the bare engine must replay exactly the controlled walk"
        assert r["us_per_step"] > 0 and r["bare_us_per_step"] > 0
        assert len(r["repeats_us"]) == 2
    # the ratios come from rounds that timed the rows they compare
    assert rows[2, 1]["scaling"] > 0 and rows[2, 2]["thread_speedup"] > 0
    # a crowd is compared with its own one-character world over the same steps; a lone character is the unit
    assert rows[1, 1]["scaling"] == 1.0 and rows[2, 1]["one_us_per_step"] > 0
    assert rows[2, 1]["scaling"] != rows[2, 1]["us_per_step"] / (2 * rows[1, 1]["us_per_step"])
    # a thread row carries what the host gave two plain processes, before and after the engine's rounds
    assert len(rows[2, 2]["host_speedups"]) == 2 and 0 < rows[2, 2]["host_speedup"] < 4
    assert rows[1, 1]["host_speedups"] == [] and rows[1, 1]["host_speedup"] != rows[1, 1]["host_speedup"]
    assert "targets" not in result, "a target is not a measurement: benchmarks/targets.py checks them"
    table = (tmp_path / "bench.md").read_text()
    assert table.count("| ode | ") == 4 and "| target | measured | met |" not in table
    assert "host, plain processes" in table
    targets = load_tool("targets", "benchmarks")
    names = [t["target"] for t in targets.targets(result)]
    assert any("ours / bare" in n for n in names) and any("speed-up" in n for n in names)
    assert "(host: " in targets.markdown(result)
    assert targets.main([str(out)]) == 0 and "| target | measured | met |" in capsys.readouterr().out



def test_the_crowd_section_lists_only_the_crowds_targets():
    # a stored run of 1 and 1,000 characters: its one-character rows are the crowd's references, measured beside
    # it, and the one-character targets are Table 8's; the crowd section shows the crowd's targets alone
    rows = [dict(engine="ode", characters=n, threads=1, us_per_step=50.0 * n, bare_us_per_step=40.0 * n,
                 over_bare=1.25, us_per_character=50.0, scaling=1.0 if n == 1 else 1.2, thread_speedup=1.0,
                 steps_per_second=1e6 / (50 * n)) for n in (1, 1000)]
    result = dict(rows=rows, steps=1000, repeats=2, cores=2, build={}, machine={})
    targets = load_tool("targets", "benchmarks")
    assert any("ours / bare" in t["target"] for t in targets.targets(result))
    crowd = targets.markdown(result, section="bench-crowd")
    table8 = targets.markdown(result, section="bench")
    assert "| ode: 1000 characters / (1000 x one) <= 1.10 | 1.200 | **no** |" in crowd
    assert "ours / bare engine <= 1.10" not in crowd and "us/step <= 0.85" not in crowd
    assert "| ode: ours / bare engine <= 1.10 (1 character) | 1.250 | **no** |" in table8
    # the library's sections quote no target
    for section in ("bench", "bench-crowd"):
        assert "target" not in bench_text.results_section(result, section=section)

@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_callgrind_counts_a_step():
    cg = bench.callgrind("ode", steps=100, warmup=20)
    assert cg is not None
    assert 300_000 < cg["total"] < 2_000_000
    assert cg["engine"] > cg["controller"] > 5_000 and cg["rest"] > 0


def test_table_8_is_the_bench_measurement(monkeypatch):
    # one timing implementation: experiments.timing() reads its rows from bench.measure_engine
    from locotest import experiments as ex

    calls = []
    real = bench.measure_engine

    def spy(*args, **kwargs):
        calls.append((args, kwargs))
        return real(*args, **kwargs)

    monkeypatch.setattr(bench, "measure_engine", spy)
    t = ex.timing(["ode"], counts=(1, 2), steps=100, repeats=2, threads=(1,))
    assert len(calls) == 1 and calls[0][0][:2] == ("ode", "bipv3")
    assert list(t["characters"]) == [1, 2] and (t["us_per_step"] > 0).all()
    assert (t["over_bare"] > 0).all() and (t["bare_us_per_step"] > 0).all()


@pytest.mark.parametrize("engine", ["drake", "mujoco-python"])
def test_an_engine_written_in_python_is_split_into_its_python_and_its_library(engine):
    # the bare library loop replays the recorded forces alone and must end where the engine is; the share in
    # Python is what its methods spend beyond that loop (the figures themselves are timings: not checked here)
    if engine == "drake" and "drake" not in locotest.engines():
        pytest.skip("pydrake is not installed")
    if engine == "mujoco-python":
        from helpers import mujoco_python
        mujoco_python()
    r = bench.python_share(engine, "instant", steps=20, repeats=2, warmup=10)
    assert r is not None and r["same_motion"], "the bare loop must replay exactly the engine's steps"
    assert r["bare_loop_us_per_step"] > 0 and r["interface_us_per_step"] > 0
    assert r["us_per_step"] >= r["interface_us_per_step"]
    assert r["python_share"] < 1 and r["over_bare_loop"] > 1
    assert engine not in [e for e in locotest.engines() if e.startswith("scratch-")]
    assert bench.python_share("ode", "instant") is None, "a built-in engine has no Python to split off"
    text = bench_text.to_markdown(dict(rows=[], python_share=[r]))
    assert f"| {engine} | " in text and "share in Python" in text


def test_pd_cost_rows_side_by_side():
    from locotest import bench
    rows = bench.pd_cost("ode", seconds=0.05, repeats=1, points=(("explicit", 0.0005), ("stable", 0.002),
                                                                 ("engine", 0.002)))
    by = {(r["pd"], r["dt"]): r for r in rows}
    assert by[("explicit", 0.0005)]["over_explicit"] == 1.0
    for r in rows:
        assert r["us_per_step"] > 0 and r["walked"] and r["realtime_characters"] > 0
    # bullet has no drive: its engine mode gets no row
    assert all(r["pd"] != "engine" for r in bench.pd_cost("bullet", seconds=0.02, repeats=1,
                                                           points=(("engine", 0.002),)))
