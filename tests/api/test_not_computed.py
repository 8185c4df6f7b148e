"""No zero that means "not computed" (issue 25): a measure a recording is too short for is a ValueError that
says how long it must be and which argument changes it; in the knob sensitivity it is NaN, "–" in the tables
and a gap with its reason in the figures."""
import inspect
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import locotest
from helpers import recorded_walk
from locotest import analysis
from locotest import experiments as ex
from locotest.experiments import knobs as kn
from locotest.results import markdown_table

ROOT = Path(__file__).resolve().parents[2]
INLINE = dict(cache_dir=None, processes=1, progress=False)


@pytest.fixture(scope="module")
def three_seconds():
    return recorded_walk(3.0)


def test_a_short_recordings_distance_says_how_long_and_which_argument(three_seconds):
    with pytest.raises(ValueError) as e:
        analysis.motion_distance(three_seconds, three_seconds)
    text = str(e.value)
    assert "covers gait steps 0.00 to" in text and "not gait steps 5 to 14" in text, text
    assert re.search(r"needs about (8|9|10)\.\d s of walk", text), text
    assert "first_step=" in text and "steps=" in text
    # with fewer steps it is computed
    assert analysis.motion_distance(three_seconds, three_seconds, first_step=1, steps=3) == 0.0


def test_a_short_recordings_mean_speed_says_how_long_and_which_argument(three_seconds):
    for fn in (analysis.mean_speed, analysis.mean_step_duration):
        with pytest.raises(ValueError) as e:
            fn(three_seconds)
        text = str(e.value)
        assert "the start of gait step 25" in text and re.search(r"needs about 1[456]\.\d s of walk", text), text
        assert "last_step=" in text and "first_step=" in text
    assert analysis.mean_speed(three_seconds, 1, 4) > 0.3
    with pytest.raises(ValueError, match="last_step must be above first_step"):
        analysis.mean_speed(three_seconds, 4, 4)


def test_step_zero_starts_at_the_first_frame_of_a_walk(three_seconds):
    # before, first_step=0 read the start of the last step (times[-1]) and gave a negative speed
    v = analysis.mean_speed(three_seconds, 0, 2)
    t1 = analysis.step_start_times(three_seconds)[1]
    z = np.interp(t1, three_seconds.time, three_seconds.root_position[:, 2]) - three_seconds.root_position[0, 2]
    assert v == pytest.approx(z / (t1 - three_seconds.time[0]))


def test_the_readme_states_the_distance_the_code_computes():
    text = (ROOT / "README.md").read_text()
    d = inspect.signature(analysis.motion_distance).parameters
    first, steps = d["first_step"].default, d["steps"].default
    assert f"first_step={first}, steps={steps}" in text
    assert f"gait steps {first}-{first + steps - 1}" in text
    assert "ten steps from the fifth" not in text
    src = (ROOT / "python" / "locotest" / "report" / "study.py").read_text()
    quick = re.search(r"if quick:\n\s+dev_kw = dict\(seconds=([\d.]+), first_step=(\d+), steps=(\d+)\)", src)
    assert quick, "the quick report's Table 5 settings moved"
    assert f"compares {quick.group(3)} steps from step {quick.group(2)} in its {quick.group(1)} s walks" in text


def test_the_readme_dask_recipe_binds_to_loopback_or_uses_tls():
    text = (ROOT / "README.md").read_text()
    assert "listen on every network interface by default" in text
    assert "dask scheduler --host 127.0.0.1" in text and "dask worker tcp://127.0.0.1:8786 --host 127.0.0.1" in text
    assert "--protocol tls" in text and "--scheduler tls://" in text


# -- the knob sensitivity ----------------------------------------------------------------------------------

def test_sobol_leaves_an_output_no_walk_could_give_nan():
    ks = [kn.Knob("a", 0.5, 2.0, 1.0), kn.Knob("b", 0.5, 2.0, 1.0)]
    x = kn.sobol_samples(ks, 8)
    rng = np.random.default_rng(0)
    fell = (rng.random(len(x)) < 0.2).astype(float)
    d = x[:, 0] + 0.1 * x[:, 1]
    # a NaN where the walk fell is filled (the largest distance); one where it did not fall is not computed
    filled = kn.sobol_analysis(ks, dict(distance=np.where(fell > 0, np.nan, d), fell=fell))
    assert filled["ST_distance"].notna().all()
    unknown = kn.sobol_analysis(ks, dict(distance=np.full(len(x), np.nan), speed=d, fell=np.zeros(len(x))))
    assert unknown["ST_distance"].isna().all() and unknown["S1_distance_conf"].isna().all()
    assert unknown["ST_speed"].notna().all()
    # an output that is the same for every walk has indices 0: no knob moves it
    assert (unknown["ST_fell"] == 0).all()


@pytest.fixture(scope="module")
def short_sensitivity():
    # 3 s walks: the default distance (gait steps 4-9) needs about 6 s
    ks = [kn.Knob("friction", 0.4, 1.6, 0.8, what="Coulomb friction")]
    return ex.sensitivity(engines=["ode"], knobs={"ode": ks}, n=2, seconds=3.0, sweep=ex.Sweep(**INLINE))


def test_a_short_sensitivity_shows_no_zero_for_a_distance_it_could_not_compute(short_sensitivity):
    res = short_sensitivity
    r = res["ranking"].set_index("knob").loc["friction"]
    for c in ("ST_distance", "S1_distance", "ST_distance_conf", "distance_low", "distance_high", "distance_default"):
        assert np.isnan(r[c]), c
    assert r["ST_speed"] == r["ST_speed"] and r["rank"] == 1
    why = res["ranking"].attrs["not_computed"]["ode"]["distance"]
    assert "default walk covers gait steps" in why and "not gait steps 4 to 9" in why and "steps=" in why, why
    assert res["ranking"].attrs["ranked_by"] == {"ode": "ST_speed"}
    # the table a user reads: "–", not 0
    table = markdown_table(kn.ranking_table(res["ranking"], "ode"))
    head, _, row = table.splitlines()
    cells = dict(zip([c.strip() for c in head.strip("|").split("|")], [c.strip() for c in row.strip("|").split("|")]))
    assert cells["ST_distance"] == "–" and cells["distance_low"] == "–", table
    assert cells["ST_fell"] == "0"  # no walk fell: a computed 0


def test_a_short_sensitivitys_figure_leaves_a_gap_and_says_why(short_sensitivity):
    fig = kn.tornado_figure(short_sensitivity["oat"], "ode")
    distance_panel, speed_panel = fig.axes
    assert not any(p.get_width() for p in distance_panel.patches), "a bar drawn for a value not computed"
    words = " ".join(t.get_text() for t in distance_panel.texts).replace("\n", " ")
    assert "distance not computed: the default walk covers gait steps" in words, words
    assert any(p.get_width() for p in speed_panel.patches)


def test_locotest_sensitivity_prints_the_reason(short_sensitivity, monkeypatch, capsys, tmp_path):
    from locotest import cli
    monkeypatch.setattr(kn, "sensitivity", lambda *a, **k: short_sensitivity)
    cli.main(["sensitivity", "--engines", "ode", "--seconds", "3", "--n", "2", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "knobs ranked by the total Sobol index of the reached speed" in out
    assert "distance not computed (–): the default walk covers gait steps" in out and "raise --seconds" in out
    assert "| 1 | friction |" in out and "| – |" in out
    assert (tmp_path / "tornado_ode.png").stat().st_size > 10000
    saved = pd.read_csv(tmp_path / "sensitivity.csv")
    assert saved["ST_distance"].isna().all()
