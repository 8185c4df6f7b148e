"""Docs in three kinds: reference pages say how things work, docs/results.md holds the generated figures, and
CHANGELOG.md holds the history.

A reference page is docs/*.md other than results.md, and README.md outside its generated sections (those
between ``<!-- locotest:begin NAME -->`` and ``<!-- locotest:end NAME -->``). A reference page names no issue
number, carries no history ("it was", "used to", "was 1.86 MB", a dated run) and holds no hand-pasted table
of measured figures: such a table is written into docs/results.md by the command that measures it.
"""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
GENERATED = re.compile(r"<!-- locotest:begin ([\w-]+) -->.*?<!-- locotest:end \1 -->", re.S)

# what a reference page may not say, and why
FORBIDDEN = [
    (re.compile(r"\b[Ii]ssues? #?\d+\b"), "an issue number (the history goes to CHANGELOG.md)"),
    (re.compile(r"\bit was\b", re.I), "history ('it was')"),
    (re.compile(r"\bused to\b", re.I), "history ('used to')"),
    (re.compile(r"\bbefore this\b", re.I), "history ('before this')"),
    (re.compile(r"\bdropped from\b", re.I), "history ('dropped from')"),
    (re.compile(r"\bno longer\b", re.I), "history ('no longer')"),
    (re.compile(r"\bwas tried\b", re.I), "history ('was tried')"),
    (re.compile(r"\bit did\b", re.I), "history ('it did')"),
    (re.compile(r"\bre-?measured\b", re.I), "history ('re-measured')"),
    (re.compile(r"\((?:was|from) \d[\w.]*\)"), "history ('(was 3.3.7)')"),
    (re.compile(r"\b(?:was|were) \d[\d.,]*\s?(?:ms|s|µs|us|MB|KB|KiB|MiB|GB|%|mm|cm)\b"), "a past measurement ('was 7.4 MB')"),
    (re.compile(r"\d[\d.,]*\s?(?:MB|KB|ms|µs|s)?\s?(?:->|→)\s?\d[\d.,]*\s?(?:MB|KB|ms|µs|s)\b"), "a before and after ('1.86 -> 1.50 MB')"),
    (re.compile(r"\btook \d"), "a timed run ('took 2.3 s'): timings belong in docs/results.md"),
    (re.compile(r"\b20\d\d-\d\d-\d\d\b"), "a dated run: dated figures belong in docs/results.md"),
]
# column names of measured tables: such a table is generated into docs/results.md, never pasted
MEASURED_COLUMNS = re.compile(r"^\|.*\b(distance to ode|ode speed|µs/step|us/step|us_per_step|wall time|heap calls)\b.*\|\s*$",
                              re.I | re.M)

def reference_pages() -> dict[str, str]:
    """Each reference page's text, by its path from the repository root; README's generated sections cut."""
    pages = {f"docs/{p.name}": p.read_text(encoding="utf-8") for p in sorted(DOCS.glob("*.md")) if p.name != "results.md"}
    pages["README.md"] = GENERATED.sub("", (ROOT / "README.md").read_text(encoding="utf-8"))
    return pages


def violations(text: str) -> list[str]:
    """What a reference page's text says that it should not, as 'line N: why: the text'."""
    bad = []
    for k, line in enumerate(text.splitlines(), 1):
        for pattern, why in FORBIDDEN:
            if pattern.search(line):
                bad.append(f"line {k}: {why}: {line.strip()[:120]}")
    for m in MEASURED_COLUMNS.finditer(text):
        k = text.count("\n", 0, m.start()) + 1
        bad.append(f"line {k}: a hand-pasted table of measured figures (generate it into docs/results.md): "
                   f"{m.group(0).strip()[:120]}")
    return bad


def test_reference_pages_hold_no_issue_numbers_history_or_measured_tables():
    bad = []
    for name, text in reference_pages().items():
        bad += [f"{name}: {v}" for v in violations(text)]
    assert not bad, "reference pages that carry history or measurements:\n" + "\n".join(bad)


def test_the_changelog_holds_release_0_1_0():
    path = ROOT / "CHANGELOG.md"
    assert path.is_file(), "CHANGELOG.md is missing"
    text = path.read_text(encoding="utf-8")
    m = re.search(r"^## \[?0\.1\.0\]?.*$", text, re.M)
    assert m, "CHANGELOG.md has no section for 0.1.0"
    body = text[m.end():].split("\n## ", 1)[0]
    assert re.search(r"^### ", body, re.M) and re.search(r"^- ", body, re.M), "the 0.1.0 section is empty"


# the checker itself: each of these must be caught, and plain reference text must not
@pytest.mark.parametrize("text", [
    "Memory (issue 12) is bounded.", "see issues #3 and 4", "Bullet's pools: it was 7.4 MB per world.",
    "MuJoCo used to refuse that one.", "Before this change the step allocated.", "The heap dropped from 1.86 MB.",
    "MuJoCo 4.1.0 (was 3.3.7)", "the cost was 46 ms a step", "heap per character 1.86 -> 1.50 MB",
    "A 10 s walk took 2.3 s of wall time.", "27 walks in 171 s, 2026-12-16", "a cylinder was tried and dropped",
    "| engine | style | distance to ode |", "| engine | threads | µs/step |",
])
def test_the_checker_catches(text):
    assert violations(text), text


@pytest.mark.parametrize("text", [
    "The default dt is 0.5 ms and the friction 0.8.", "Stops are soft (stop CFM 0.1, ERP 0.2).",
    "Its cost per step is Table 8's, in [results.md](results.md#cost-per-step-table-8-locotest-bench).",
    "| option | default | accepts | what it is, and why this default |", "The issue tracker takes bug reports.",
])
def test_the_checker_passes(text):
    assert not violations(text), text
