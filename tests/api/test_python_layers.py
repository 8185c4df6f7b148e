"""The Python package in layers: no module imports one above it, imports inside functions included.

Layers, bottom to top: the core and what the World is built from (``_core``, ``data``, ``terrain``,
``character_generator``, ``registry``) -> ``recording``, ``recording_file`` -> ``world`` ->
``analysis``, ``scene``, ``gait`` -> ``render``, ``export``, ``viewer``, ``plotting`` -> ``experiments``,
``bench`` (they compute tables and figures) -> ``results`` (Markdown tables, stamps, sections) -> ``report``
(the text of every experiment) -> ``cli`` (argparse, one module per command). The package's ``__init__`` is
the façade above them all; a name imported from it counts as an import of the module that defines it. A layer
below reaches one above only through a registration (``Recording.video``: ``render`` registers itself,
``World.to_mjcf``: ``export``). No upward import is tolerated."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "locotest"
LAYERS = [
    {"_core", "_testing", "data", "terrain", "character_generator", "registry", "soft_stops"},
    {"drake_engine"},
    {"recording", "recording_file"},
    {"world"},
    {"analysis", "scene", "gait"},
    {"render", "export", "viewer", "plotting"},
    {"experiments", "bench"},
    {"results"},
    {"report"},
    {"cli"},
]


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts) or "__init__"


def layer(module: str) -> int | None:
    top = module.split(".")[0]
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    return None


def facade_names() -> dict[str, str]:
    """What the package's __init__ re-exports: name -> the module that defines it."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            for a in node.names:
                out[a.asname or a.name] = node.module or a.name
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = "__init__"
    return out


def imports_of(path: Path, facade: dict[str, str]) -> set[str]:
    me = module_name(path)
    package = me.split(".") if path.name == "__init__.py" else me.split(".")[:-1]
    if me == "__init__":
        package = []
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name[len("locotest."):] for a in node.names if a.name.startswith("locotest.")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            elif node.module and (node.module == "locotest" or node.module.startswith("locotest.")):
                module = node.module[len("locotest."):] if node.module != "locotest" else ""
            else:
                continue
            for a in node.names:
                sub = f"{module}.{a.name}" if module else a.name
                if (PACKAGE / Path(*sub.split("."))).with_suffix(".py").exists() or (PACKAGE / Path(*sub.split("."))).is_dir():
                    found.add(sub)
                elif not module:
                    found.add(facade.get(a.name, "__init__"))
                else:
                    found.add(module)
    found.discard(me)
    return found


def edges():
    facade = facade_names()
    for f in sorted(PACKAGE.rglob("*.py")):
        me = module_name(f)
        if me == "__init__":
            continue
        for dep in imports_of(f, facade):
            yield me, dep


def test_every_module_has_a_layer():
    missing = sorted({m for m, _ in edges() if layer(m) is None} |
                     {module_name(f) for f in PACKAGE.rglob("*.py") if module_name(f) != "__init__"
                      and layer(module_name(f)) is None})
    assert not missing, f"modules with no layer: {missing}"


def test_no_module_imports_a_layer_above_it():
    upward = sorted({(me, dep.split(".")[0]) for me, dep in edges() if dep == "__init__" or layer(dep) > layer(me)})
    assert not upward, "imports of a layer above (or of the package's façade):\n" + "\n".join(f"{m} -> {d}" for m, d in upward)


def test_an_import_inside_a_function_counts():
    # every relative import of the package made inside a function is among the module's imports
    facade = facade_names()
    seen = 0
    for f in sorted(PACKAGE.rglob("*.py")):
        inner = [n for fn in ast.walk(ast.parse(f.read_text())) if isinstance(fn, ast.FunctionDef)
                 for n in ast.walk(fn) if isinstance(n, ast.ImportFrom) and n.level and n.module]
        found = imports_of(f, facade)
        for n in inner:
            assert any(d == n.module.split(".")[0] or d.split(".")[-1] == n.module.split(".")[-1]
                       or d.startswith(n.module.split(".")[0]) or d.endswith(n.module) for d in found), (f, n.module)
            seen += 1
    assert seen > 10
