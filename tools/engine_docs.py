"""Writes (or checks) the option tables of docs/engines.md from the options each engine declares.

Each table stands between `<!-- options: NAME -->` and `<!-- end options: NAME -->`; the text around it is
hand-written. The declarations (name, type, default, range, doc) live once, in each adapter's OptionTable.

    .venv/bin/python tools/engine_docs.py           # rewrite the tables of the engines this build has
    .venv/bin/python tools/engine_docs.py --check   # exit 1 if a table differs from the declarations
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "engines.md"
PACKAGE_PYTHON_ENGINES = ("drake",)  # registered by `import locotest` (locotest/drake_engine.py)
BLOCK = re.compile(r"(<!-- options: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- end options: (?P=name) -->)", re.S)


def _value(o, v) -> str:
    if o["type"] == "flag":
        return "True" if v else "False"
    if o["type"] == "word":
        return f'`"{v}"`'
    return f"{v:g}" if isinstance(v, float) else str(v)


def table(engine: str) -> str:
    import locotest

    rows = ["| option | default | accepts | what it is, and why this default |", "| --- | --- | --- | --- |"]
    for o in locotest.engine_options(engine):
        doc = o["doc"].replace("|", "\\|")
        rows.append(f"| `{o['name']}` | {_value(o, o['default'])} | {o['accepts']} | {doc} |")
    return "\n".join(rows) + "\n"


def render(text: str, engines) -> str:
    def sub(m):
        name = m.group("name")
        return m.group(1) + (table(name) if name in engines else m.group("body")) + m.group(4)

    return BLOCK.sub(sub, text)


def main(argv=None) -> int:
    import locotest

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true")
    args = p.parse_args(argv)
    text = DOC.read_text()
    # the built-in engines and the package's own engine written in Python (drake, where pydrake is installed);
    # those registered at run time by others (plugins, examples) document themselves
    engines = {e for e in locotest.engines() if locotest.engine_info(e)["origin"] == "built in"}
    engines |= {e for e in PACKAGE_PYTHON_ENGINES if e in locotest.engines()}
    missing = engines - {m.group("name") for m in BLOCK.finditer(text)}
    new = render(text, engines)
    if args.check:
        stale = new != text
        if stale:
            print("docs/engines.md: option tables differ from the declarations; run tools/engine_docs.py")
        for e in sorted(missing):
            print(f"docs/engines.md has no option table for {e} (add '<!-- options: {e} -->' ... block)")
        return 1 if stale or missing else 0
    DOC.write_text(new)
    print(f"docs/engines.md: option tables of {', '.join(sorted(engines & {m.group('name') for m in BLOCK.finditer(new)}))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
