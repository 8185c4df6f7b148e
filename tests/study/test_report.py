"""The quick report end to end: every table, figure and results section. Its run time is a benchmark, written
into the results section it produces (locotest report --quick), never asserted here."""
import os
import subprocess
import sys

from locotest.report import run_time_line
from locotest.results import read_section


def test_quick_report_writes_every_table_figure_and_section(tmp_path, study_cache):
    # the study tier's cache: a walk another study test made is read, not walked again
    env = dict(os.environ, LOCOTEST_CACHE=str(study_cache))
    out = subprocess.run([sys.executable, "-m", "locotest.cli", "report", "--quick", "--out", str(tmp_path),
                          "--results", str(tmp_path / "results.md")], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    text = (tmp_path / "report.md").read_text()
    for table in ("Table 5", "Table 6", "Table 7", "Table 8"):
        assert table in text
    assert "## Slopes and stairs" in text
    assert "Characters of other proportions" in text
    for fig in ("deviation", "root_paths", "links", "joints", "gait", "snapshots", "terrain", "proportions"):
        assert (tmp_path / f"{fig}.png").stat().st_size > 5000
    section = read_section("report", tmp_path / "results.md")
    assert section is not None and "Table 8" in section and "Machine:" in section and "![" not in section
    assert "Computed in " in section and "reading what it could from the result cache" in section


def test_the_run_time_line_judges_the_target_only_from_an_empty_cache():
    assert run_time_line(420.4, quick=True, cached=False).endswith("under 600 s: met.")
    assert "**not met**" in run_time_line(690.0, quick=True, cached=False)
    assert "judged without the cache" in run_time_line(100.0, quick=True, cached=True)
    assert "target" not in run_time_line(3000.0, quick=False, cached=False)
