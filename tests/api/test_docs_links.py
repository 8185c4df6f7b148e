"""Citations of the docs from the code resolve, and nothing cites a document the repository does not have.

Comments in cpp/, bindings/ and python/ cite docs/controller.md by heading (``docs/controller.md#pd-law``) or by
quirk (``docs/controller.md, Q2``); any ``docs/<name>.md#<anchor>`` must name a heading of that file, with
anchors made as GitHub makes them. The reference specification the controller was built from is not part of
the repository, so no file may cite it or the folder it lives in.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
CODE_DIRS = ("cpp", "bindings", "python")
CODE_SUFFIXES = {".h", ".cc", ".cpp", ".hpp", ".py", ".pyi"}
SKIP_DIRS = {".git", ".venv", "build", "out", "__pycache__", "node_modules"}

ANCHOR_CITE = re.compile(r"docs/([\w-]+)\.md#([\w-]+)")
QUIRK_CITE = re.compile(r"docs/controller\.md, (Q\d+)\b")
QUIRK_MENTION = re.compile(r"\bQ\d{1,2}\b")
# a section label of the old specification at the start of a comment: "9.2: ...", "8.1-8.3: ...", "5: ..."
SECTION_LABEL = re.compile(r"^\s*\d{1,2}(\.\d{1,2})?(-\d{1,2}(\.\d{1,2})?)?:")
# what nothing may cite: the specification file, and the folder outside the repository that holds it
FORBIDDEN = ("CONTROLLER" + ".md", "../" + "shared", "/work/" + "shared")


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lowercase, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link keeps its text
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(markdown: str) -> set[str]:
    """Every heading anchor of a markdown text (code fences skipped; repeated headings get -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    fence = False
    for line in markdown.splitlines():
        if line.lstrip().startswith("```"):
            fence = not fence
            continue
        m = None if fence else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        a = github_anchor(m.group(1))
        n = seen.get(a, 0)
        seen[a] = n + 1
        out.add(a if n == 0 else f"{a}-{n}")
    return out


def quirk_headings(anchor_set: set[str]) -> set[str]:
    """The quirk names (Q1, Q2, ...) that have a heading of their own."""
    return {m.group(1).upper() for a in anchor_set if (m := re.match(r"^(q\d+)(-|$)", a))}


def broken_citations(text: str, doc_anchors: dict[str, set[str]]) -> list[str]:
    """Citations in `text` that do not resolve; `doc_anchors` maps a doc's name (no .md) to its anchors."""
    bad = []
    for m in ANCHOR_CITE.finditer(text):
        doc, anchor = m.group(1), m.group(2)
        if doc not in doc_anchors:
            bad.append(f"{m.group(0)}: there is no docs/{doc}.md")
        elif anchor not in doc_anchors[doc]:
            bad.append(f"{m.group(0)}: docs/{doc}.md has no heading with this anchor")
    quirks = quirk_headings(doc_anchors.get("controller", set()))
    for m in QUIRK_CITE.finditer(text):
        if m.group(1) not in quirks:
            bad.append(f"{m.group(0)}: docs/controller.md has no heading for {m.group(1)}")
    return bad


def cpp_comments(text: str) -> list[tuple[int, str]]:
    """(line, text) of every // and /* */ comment of C++ source, string and character literals skipped."""
    out, i, n, line = [], 0, len(text), 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            line += text.count("\n", i, j)
            i = j + 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append((line, re.sub(r"^/*[<!]?\s*", "", text[i + 2:j])))  # "///<" and "//!" markers off
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i)
            j = n if j < 0 else j
            for k, part in enumerate(text[i + 2:j].split("\n")):
                out.append((line + k, part.strip(" *")))
            line += text.count("\n", i, j)
            i = j + 2
        else:
            i += 1
    return out


def python_comments(text: str) -> list[tuple[int, str]]:
    import io
    import tokenize
    return [(t.start[0], t.string.lstrip("# ")) for t in tokenize.generate_tokens(io.StringIO(text).readline)
            if t.type == tokenize.COMMENT]


def repo_files() -> list[Path]:
    """The files git tracks or would track (or, without git, every file outside build and tool folders)."""
    try:
        names = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                               capture_output=True, check=True).stdout
        files = [ROOT / n for n in names.decode().split("\0") if n]
        if files:
            return [f for f in files if f.is_file()]
    except (OSError, subprocess.CalledProcessError):
        pass
    out = []
    for base, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
        out += [Path(base) / n for n in names]
    return out


def code_files() -> list[Path]:
    return [f for f in repo_files()
            if f.suffix in CODE_SUFFIXES and f.relative_to(ROOT).parts[0] in CODE_DIRS]


def doc_anchor_table() -> dict[str, set[str]]:
    return {p.stem: anchors(p.read_text(encoding="utf-8")) for p in DOCS.glob("*.md")}


def comments_of(path: Path) -> list[tuple[int, str]]:
    text = path.read_text(encoding="utf-8")
    return python_comments(text) if path.suffix in (".py", ".pyi") else cpp_comments(text)


def test_controller_doc_has_every_quirk_heading():
    quirks = quirk_headings(doc_anchor_table()["controller"])
    assert {f"Q{i}" for i in range(1, 17)} <= quirks, f"missing quirk headings: {sorted(quirks)}"


def test_code_citations_resolve():
    table = doc_anchor_table()
    bad = []
    for f in code_files():
        for line, text in comments_of(f):
            bad += [f"{f.relative_to(ROOT)}:{line}: {b}" for b in broken_citations(text, table)]
    assert not bad, "broken citations of the docs:\n" + "\n".join(bad)


def test_code_comments_cite_quirks_and_sections_through_the_docs():
    """A comment naming a quirk names docs/controller.md with it; no bare section label of the old
    specification (``// 9.2: ...``) is left, since the repository has no document those numbers refer to."""
    bad = []
    for f in code_files():
        for line, text in comments_of(f):
            if QUIRK_MENTION.search(text) and "docs/controller.md" not in text:
                bad.append(f"{f.relative_to(ROOT)}:{line}: a quirk without docs/controller.md: {text.strip()}")
            if SECTION_LABEL.match(text):
                bad.append(f"{f.relative_to(ROOT)}:{line}: a bare section number: {text.strip()}")
    assert not bad, "\n".join(bad)


def test_citations_found_in_the_code():
    # the scan sees the code's citations at all (a wrong folder or pattern would make the test above vacuous)
    n = sum(len(ANCHOR_CITE.findall(t)) + len(QUIRK_CITE.findall(t))
            for f in code_files() for _, t in comments_of(f))
    assert n >= 40, f"only {n} citations of the docs found in {CODE_DIRS}"


def test_nothing_cites_the_specification_or_the_shared_folder():
    me = Path(__file__).resolve()
    bad = []
    for f in repo_files():
        if f.resolve() == me:
            continue
        try:
            text = f.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # binary files
        for k, line in enumerate(text.splitlines(), 1):
            for word in FORBIDDEN:
                if word in line:
                    bad.append(f"{f.relative_to(ROOT)}:{k}: cites {word}: {line.strip()[:100]}")
    assert not bad, "\n".join(bad)


# the checker itself: a broken citation must be reported, a good one not
TABLE = {"controller": {"pd-law", "q2-middle-axis-stop", "q13-the-behaviour-layer-runs-on-a-fixed-dt"},
         "engines": {"ode-and-ode-quick"}}


@pytest.mark.parametrize("text", [
    "// see docs/controller.md#pd-lawx", "// docs/controller.md, Q7: gone", "// docs/controlr.md#pd-law",
    "// docs/engines.md#bullet", "// docs/controller.md#q2",
])
def test_a_broken_citation_is_reported(text):
    assert broken_citations(text, TABLE), text


@pytest.mark.parametrize("text", [
    "// the PD law (docs/controller.md#pd-law)", "// docs/controller.md, Q2: middle stop",
    "// docs/controller.md, Q13: fixed dt", "// docs/engines.md#ode-and-ode-quick", "// no citation at all",
])
def test_a_good_citation_passes(text):
    assert not broken_citations(text, TABLE), text


def test_github_anchors():
    assert github_anchor("The character frame, d and v") == "the-character-frame-d-and-v"
    assert github_anchor("Q2: middle-axis stop") == "q2-middle-axis-stop"
    assert github_anchor("The World's step") == "the-worlds-step"
    assert github_anchor("`ode` and ode-quick") == "ode-and-ode-quick"
    assert anchors("# A\n```\n# not a heading\n```\n## A\n") == {"a", "a-1"}


def test_cpp_comment_extraction():
    src = ('int a = 1;  // one\nconst char* s = "// not a comment";\n/* two\n   three */ int Q2;\n'
           'int b = -1;  ///< < 0: off\n')
    assert cpp_comments(src) == [(1, "one"), (3, "two"), (4, "three"), (5, "< 0: off")]


def test_controller_doc_snippet_runs():
    text = (DOCS / "controller.md").read_text(encoding="utf-8")
    m = re.search(r"```python\n(.*?)```", text, re.S)
    assert m and text.index("```python") < text.index("\n## "), "docs/controller.md must open with a python snippet"
    r = subprocess.run([sys.executable, "-c", m.group(1)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "normal" in r.stdout


MD_LINK = re.compile(r"\]\((?!https?:)([\w./-]*?)(?:#([\w-]+))?\)")


def test_links_between_the_docs_resolve():
    """Markdown links inside docs/*.md ([text](other.md#anchor), [text](#anchor)) point at existing headings."""
    table = doc_anchor_table()
    bad = []
    for p in sorted(DOCS.glob("*.md")):
        for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            for m in MD_LINK.finditer(line):
                target, anchor = m.group(1), m.group(2)
                if target and not target.endswith(".md"):
                    continue  # images and other files
                doc = Path(target).stem if target else p.stem
                if target and not (DOCS / target).is_file():
                    bad.append(f"docs/{p.name}:{k}: no file docs/{target}")
                elif anchor and anchor not in table.get(doc, set()):
                    bad.append(f"docs/{p.name}:{k}: docs/{doc}.md has no heading #{anchor}")
    assert not bad, "\n".join(bad)
