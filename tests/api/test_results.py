"""docs/results.md is generated: each command replaces its own section between markers, stamped."""
import json
from pathlib import Path

import pytest

from locotest import results
from locotest.report import bench
from locotest.cli import main

ROOT = Path(__file__).resolve().parents[2]
# the stored runs, one per release; latest.json is what the last local `locotest bench` wrote (not kept)
STORED = sorted(p for p in (ROOT / "benchmarks" / "results").glob("*.json") if p.name != "latest.json")


def test_a_section_is_replaced_and_the_others_kept(tmp_path):
    path = tmp_path / "results.md"
    results.write_section("report", "tables of run one", path)
    results.write_section("bench", "bench tables", path)
    results.write_section("report", "tables of run two", path)
    text = path.read_text()
    assert "run one" not in text and text.count("tables of run two") == 1 and "bench tables" in text
    assert text.index("<!-- locotest:begin report -->") < text.index("<!-- locotest:begin bench -->")
    assert results.read_section("bench", path) == "bench tables"
    # a section written first goes before the sections that come after it in ORDER
    results.write_section("original-comparison", "ours and the original", path)
    text = path.read_text()
    assert text.index("begin original-comparison") < text.index("begin report")


def test_a_bad_section_name_is_refused(tmp_path):
    with pytest.raises(ValueError, match="section name"):
        results.write_section("Report <!--", "x", tmp_path / "r.md")


def test_the_stamp_names_build_and_machine():
    import locotest
    text = results.stamp(locotest.build_info(), results.machine())
    for word in ("locotest", "source hash", "ode", "flags", "cores", "Machine"):
        assert word in text
    # every engine with its library and version, as the registry reports them
    for engine, library in locotest.build_info()["libraries"].items():
        assert f"{engine} ({library})" in text
    assert results.machine()["cores"] >= 1


def test_one_stored_bench_run_per_release():
    names = [p.name for p in STORED]
    assert names and all(n.removesuffix(".json").count(".") == 2 for n in names), names


@pytest.mark.skipif(not STORED, reason="no stored bench run")
def test_bench_renders_a_stored_run_without_measuring(tmp_path, capsys):
    out = tmp_path / "results.md"
    main(["bench", "--from", str(STORED[-1]), "--markdown", str(out)])
    body = results.read_section("bench", out)
    stored = json.loads(STORED[-1].read_text())
    assert body is not None and "| engine | characters | threads |" in body
    assert f"| {stored['rows'][0]['engine']} | {stored['rows'][0]['characters']} |" in body
    assert stored["build"]["source_hash"][:12] in body and bench.command_line(stored) in body


def test_docs_results_holds_every_generated_section_stamped():
    path = ROOT / "docs" / "results.md"
    for name in ("original-comparison", "report", "bench", "terrain"):
        body = results.read_section(name, path)
        assert body is not None, f"docs/results.md lacks the '{name}' section"
        assert "Build: locotest" in body and "Machine:" in body and "Written by `" in body, name
