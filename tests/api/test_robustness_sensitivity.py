"""Robustness maps and engine-knob sensitivity on cases with known answers, and once on real walks."""
import math

import numpy as np
import pandas as pd
import pytest

import locotest

from locotest import experiments as ex
from locotest.experiments import knobs as kn
from locotest.experiments import robustness as rb

INLINE = dict(cache_dir=None, processes=1, progress=False)
GRID = tuple(float(m) for m in range(100, 1201, 100))


def edge(job):
    """A synthetic edge of survival: stronger backwards, weaker late in the step, past the grid at 180."""
    return 400.0 + 900.0 * max(0.0, -math.cos(math.radians(job["direction"]))) ** 2 - 150.0 * job["phase"]


def smooth_stub(job):
    return job["magnitude"] < edge(job)


def test_map_of_a_synthetic_edge_recovers_it_within_the_grid_resolution():
    df = ex.robustness_map(engines=["stub"], directions=8, phases=4, grid=GRID, bisections=3,
                           sweep=ex.Sweep(**INLINE), probe=smooth_stub)
    assert len(df) == 8 * 4
    resolution = 100.0 / 2 ** 3
    for _, r in df.iterrows():
        e = edge(dict(direction=r["direction_deg"], phase=r["phase"]))
        if e >= GRID[-1]:
            assert r["capped"] and r["survived_n"] == GRID[-1] and np.isnan(r["first_fail_n"])
            continue
        assert r["survived_n"] < e <= r["first_fail_n"], (r["direction_deg"], r["phase"], e)
        assert r["first_fail_n"] - r["survived_n"] <= resolution
    s = ex.robustness_summary(df)
    assert s.loc[0, "engine"] == "stub" and s.loc[0, "capped_cells"] == df["capped"].sum() > 0
    assert s.loc[0, "mean_survived_impulse"] == pytest.approx(df["survived_n"].mean() * 0.2)
    # the weakest cell is forward, at the latest phase
    assert s.loc[0, "weakest_direction_deg"] in (0.0, 45.0, 315.0) and s.loc[0, "weakest_phase"] == 0.75


def test_a_chaotic_edge_gives_the_lower_bound_of_every_tried_magnitude():
    # survives below 500 N except for a hole at 250-320 N: the measure stops below the hole
    def holey(job):
        return job["magnitude"] < 500 and not 250 <= job["magnitude"] < 320

    df = ex.robustness_map(engines=["stub"], directions=1, phases=1, grid=GRID, bisections=3,
                           sweep=ex.Sweep(**INLINE), probe=holey)
    r = df.iloc[0]
    assert r["survived_n"] < 250 <= r["first_fail_n"] and r["first_fail_n"] - r["survived_n"] <= 12.5


def test_the_map_table_and_figure(tmp_path):
    df = ex.robustness_map(engines=["a", "b"], directions=4, phases=2, grid=GRID, bisections=1,
                           sweep=ex.Sweep(**INLINE), probe=smooth_stub)
    t = rb.robustness_table(df)
    assert list(t.columns) == ["engine", "phase", "0°", "90°", "180°", "270°"] and len(t) == 4
    assert " / " in t.loc[0, "0°"]
    # the onset phases (fractions of a step) stay readable whatever number format renders the table
    assert list(t["phase"]) == ["0", "0.5", "0", "0.5"]
    from locotest.report.beyond import _fmt_table
    assert "| a | 0.5 |" in _fmt_table(t, spec=".0f")
    from locotest.plotting import save
    save(rb.polar_figure(df), tmp_path / "polar.png")
    assert (tmp_path / "polar.png").stat().st_size > 10000


@pytest.mark.parametrize("kw, match", [(dict(directions=0), "directions"), (dict(grid=(200.0, 100.0)), "grid"),
                                       (dict(window=0), "window"), (dict(bisections=-1), "bisections")])
def test_map_rejects_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        ex.robustness_map(engines=["stub"], probe=smooth_stub, sweep=ex.Sweep(**INLINE), **kw)


def test_map_on_real_walks_brackets_a_push():
    # forward pushes on ODE's normal walk: 150 N for 0.2 s is survived, 3000 N is not
    df = ex.robustness_map(engines=["ode"], directions=1, phases=1, grid=(150.0, 3000.0), bisections=0,
                           window=2.0, onset_step=3, sweep=ex.Sweep(**INLINE))
    r = df.iloc[0]
    assert r["walks_unpushed"] and r["survived_n"] == 150.0 and r["first_fail_n"] == 3000.0


A, B = 7.0, 0.1


def ishigami(job):
    x = job["values"]
    y = math.sin(x["x1"]) + A * math.sin(x["x2"]) ** 2 + B * x["x3"] ** 4 * math.sin(x["x1"])
    return dict(y=y)


def ishigami_indices():
    """The Ishigami function's analytic first-order and total Sobol indices (x uniform on [-pi, pi])."""
    v1 = 0.5 * (1 + B * math.pi ** 4 / 5) ** 2
    v2 = A ** 2 / 8
    v13 = B ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return [v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]


def test_sobol_of_the_ishigami_function_recovers_its_known_indices():
    ks = [kn.Knob(f"x{i}", -math.pi, math.pi, 0.0, scale="linear") for i in (1, 2, 3)]
    out = ex.sensitivity(engines=["ishigami"], knobs={"ishigami": ks}, model=ishigami, n=1024,
                         sweep=ex.Sweep(**INLINE))
    s1, st = ishigami_indices()
    sob = out["sobol"].set_index("knob")
    for i, name in enumerate(("x1", "x2", "x3")):
        assert sob.loc[name, "S1_y"] == pytest.approx(s1[i], abs=0.05), name
        assert sob.loc[name, "ST_y"] == pytest.approx(st[i], abs=0.05), name
    # the ranking follows the total index: x1, x2, x3
    assert list(out["ranking"]["knob"]) == ["x1", "x2", "x3"]
    assert len(out["samples"]) == 1024 * (3 + 2)
    # one at a time: x2 alone at either end of its range leaves sin(x2)^2 = 0, as at the default
    oat = out["oat"].set_index("knob")
    assert oat.loc["x2", "y_low"] == pytest.approx(0.0, abs=1e-12) and oat.loc["x2", "y_high"] == pytest.approx(0.0, abs=1e-12)



def test_the_sobol_intervals_are_the_same_on_every_run():
    # the bootstrap half-widths come from a seeded generator, seed 0 (the default) included
    ks = [kn.Knob(f"x{i}", -math.pi, math.pi, 0.0, scale="linear") for i in (1, 2, 3)]
    u = kn.sobol_samples(ks, 64)
    y = {"y": np.array([ishigami(dict(values=dict(zip(("x1", "x2", "x3"), row))))["y"] for row in u])}
    first, again = kn.sobol_analysis(ks, y), kn.sobol_analysis(ks, y)
    assert (first["ST_y_conf"] > 0).all()
    pd.testing.assert_frame_equal(first, again)
    assert not kn.sobol_analysis(ks, y, seed=1).equals(first)

def test_knobs_come_from_the_registry():
    import locotest
    for e in locotest.engines():
        ks = kn.engine_knobs(e)
        names = [k.name for k in ks]
        declared = {o["name"] for o in locotest.engine_options(e)}
        # every engine that declares the shared friction option has it as a knob (drake has its own friction_scale)
        assert names[0] == "dt" and ("friction" in names) == ("friction" in declared), e
        assert set(names) - {"dt"} <= declared
        for k in ks:
            assert k.low < k.high and k.low <= k.default <= k.high
    with pytest.raises(ValueError, match="low < high"):
        kn.Knob("friction", 2.0, 1.0, 1.5)


def test_sensitivity_on_real_walks(tmp_path):
    ks = [kn.Knob("dt", 0.00025, 0.001, 0.0005, what="time step"), kn.Knob("friction", 0.4, 1.6, 0.8)]
    sweep = ex.Sweep(**INLINE)
    out = ex.sensitivity(engines=["ode"], knobs={"ode": ks}, n=2, seconds=5.0, first_step=3, steps=3, sweep=sweep)
    oat = out["oat"].set_index("knob")
    assert oat.loc["dt", "distance_default"] == 0.0
    assert oat.loc["dt", "distance_high"] > 0 and oat.loc["dt", "speed_default"] > 0.5
    assert set(out["ranking"]["rank"]) == {1, 2}
    assert {"ST_distance", "S1_speed", "ST_fell"} <= set(out["sobol"].columns)
    # every walk of the sweep is one row of its tidy table, its knob values as columns
    t = sweep.tidy()
    assert len(t) == 1 + 2 * 2 + 2 * (2 + 2) and {"dt", "options.friction", "engine", "fell"} <= set(t.columns)
    from locotest.experiments.tidy import write_parquet
    import pandas as pd
    back = pd.read_parquet(write_parquet(t, tmp_path / "runs.parquet"))
    assert len(back) == len(t)
    from locotest.plotting import save
    save(kn.tornado_figure(out["oat"], "ode"), tmp_path / "tornado.png")
    assert (tmp_path / "tornado.png").stat().st_size > 10000


def test_sensitivity_rejects_bad_parameters():
    with pytest.raises(ValueError, match="power of 2"):
        ex.sensitivity(engines=["ode"], n=3, sweep=ex.Sweep(**INLINE))


def test_cli_robustness_writes_the_table_figure_and_runs(tmp_path):
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "locotest.cli", "robustness", "--engines", "ode", "--directions", "1",
                          "--phases", "1", "--grid", "150,3000", "--bisections", "0", "--window", "2",
                          "--onset-step", "3", "--no-cache", "--processes", "1", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| ode | 0 | 150 / 3000 |" in out.stdout and "mean_survived_impulse" in out.stdout
    import pandas as pd
    runs = pd.read_parquet(tmp_path / "runs.parquet")
    assert len(runs) == 2 and set(runs["sweep"]) == {"unpushed walks", "robustness map"}
    assert (tmp_path / "robustness_polar.png").stat().st_size > 10000


@pytest.mark.parametrize("args, message", [(["--workers", "0"], "expected a whole number >= 1"),
                                           (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with"),
                                           (["--grid", "a:b"], "FIRST:LAST:STEP")])
def test_cli_rejects_bad_sweep_arguments(args, message):
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "locotest.cli", "robustness", *args], capture_output=True, text=True)
    assert out.returncode == 2 and message in out.stderr, out.stderr


def test_the_full_size_estimate_scales_with_the_measured_pace():
    from locotest.report import beyond
    quick = beyond.SIZES["quick"]
    df = ex.robustness_map(engines=["ode"], sweep=ex.Sweep(**INLINE), probe=smooth_stub, **quick["robustness"])
    ks = [k for k in kn.engine_knobs("ode") if k.name in quick["knobs"]]
    sens = ex.sensitivity(engines=["ode"], knobs={"ode": ks}, model=lambda job: dict(y=sum(job["values"].values())),
                          n=quick["sensitivity"]["n"], sweep=ex.Sweep(**INLINE))
    section = dict(size="quick", map=df, sensitivity=sens, robustness_seconds=10.0, sensitivity_seconds=10.0)
    one = beyond.estimate_seconds(section)
    walks_quick = 1 + 2 * len(ks) + 2 * (len(ks) + 2)
    walks_full = 1 + 2 * len(kn.engine_knobs("ode")) + 16 * (len(kn.engine_knobs("ode")) + 2)
    # the sensitivity part alone grows by the walks and their length; the map part by cells and probes
    assert one > 10.0 * (walks_full * 8.0) / (walks_quick * 5.0)
    assert beyond.estimate_seconds(dict(section, robustness_seconds=20.0, sensitivity_seconds=20.0)) == \
        pytest.approx(2 * one)


@pytest.mark.parametrize("engine", locotest.engines())
def test_every_knob_end_is_a_value_its_engine_takes(engine):
    # the range's ends and the default, as a sweep hands them to a walk, build a World of that engine (an
    # integer knob such as position_iterations must arrive as an int)
    for k in kn.engine_knobs(engine):
        for v in (k.value(0.0), k.default, k.value(1.0)):
            job = kn._walk_job(engine, "bipv3", "normal", 1.0, {k.name: v})
            locotest.World(engine, dt=job["dt"], **job["options"])
