"""The original's figures live in one file (python/locotest/data/original.json) that tests, report and bench read."""
import pytest

from helpers import load_tool

from locotest import data, report


def test_original_figures_are_read_from_the_data_file():
    o = data.original()
    assert set(o["styles"]) == {"instant", "bipv3"}
    assert o["styles"]["instant"]["normal"]["speed"] == 0.77
    assert o["cost"]["us_per_step"]["ode"] == 45.5
    o["cost"]["us_per_step"]["ode"] = 1.0
    assert data.original()["cost"]["us_per_step"]["ode"] == 45.5, "original() must hand out a copy"


@pytest.fixture
def changed_original(monkeypatch):
    o = data.original()
    o["cost"]["us_per_step"]["ode"] = 12.5
    o["styles"]["instant"]["normal"]["speed"] = 0.42
    monkeypatch.setattr(data, "_original_file", lambda: o)
    return o


def test_report_and_bench_follow_the_data_file(changed_original):
    note = report.original_note()
    assert "0.42 m/s" in note and "12.5 µs" in note
    rows = [dict(engine="ode", characters=1, threads=1, us_per_step=11.0, over_bare=1.0)]
    t = [t for t in load_tool("targets", "benchmarks").targets(dict(rows=rows)) if "us/step" in t["target"]]
    assert len(t) == 1 and "12.5" in t[0]["target"] and t[0]["met"] == (11.0 <= 0.85 * 12.5)
