"""The layers are enforced: only an adapter (cpp/locotest/engines/<name>/) sees an engine's include paths or
includes an engine header. Both checks are allow-lists, so a new engine's SDK fails them without the test
having to know its name."""
import glob
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)
# what engine-neutral code may include besides the standard library: the project's own headers, Eigen,
# nlohmann_json, pybind11 (bindings only), a few POSIX headers and the SSE intrinsics
ALLOWED = re.compile(r"^(locotest/|Eigen/|nlohmann/|pybind11/|dlfcn\.h$|pthread\.h$|unistd\.h$|sys/|[a-z]*mmintrin\.h$)")
LAYER_ORDER = ["core", "controller", "engine", "world", "testing", "engines", "bindings"]


def layer_of(path: Path) -> str:
    rel = path.relative_to(ROOT).as_posix()
    if rel.startswith("bindings/"):
        return "bindings"
    part = rel.split("/")[2] if rel.startswith("cpp/locotest/") and rel.count("/") >= 3 else ""
    if part in ("core", "controller", "engine", "engines", "testing"):
        return part
    return "world"  # cpp/locotest/world.*, step_pool.*, recording.*: the World layer


def includes(path: Path):
    return [(kind, name) for kind, name in INCLUDE.findall(path.read_text())]


def sources(*folders):
    for folder in folders:
        for f in sorted((ROOT / folder).rglob("*")):
            if f.suffix in (".h", ".cc"):
                yield f


def neutral_sources():
    """Every C++ file but the adapters' own folders (the registration of the built engines is generated in the
    build tree from cmake/builtin_engines.cc.in)."""
    for f in sources("cpp", "bindings"):
        rel = f.relative_to(ROOT).parts
        if len(rel) > 4 and rel[2] == "engines":
            continue
        yield f


def test_engine_neutral_code_includes_only_allowed_headers():
    offenders = []
    for f in neutral_sources():
        for kind, name in includes(f):
            std = kind == "<" and "/" not in name and "." not in name  # <vector>, <cmath>
            local = kind == '"' and (f.parent / name).exists()
            if not (std or local or ALLOWED.match(name)):
                offenders.append(f"{f.relative_to(ROOT)}: #include {kind}{name}")
    assert not offenders, "engine-neutral code includes a header it may not:\n" + "\n".join(offenders)


def test_a_layer_includes_only_layers_below_it():
    below = {"core": {"core"}, "controller": {"core", "controller"}, "engine": {"core", "engine"},
             "world": {"core", "controller", "engine", "world"},
             # the tests' hooks (golden-instant replay, controller probes): the controller on a model, no engine
             "testing": {"core", "controller", "testing"},
             "engines": {"core", "engine", "engines"}, "bindings": set(LAYER_ORDER)}
    offenders = []
    for f in sources("cpp", "bindings"):
        layer = layer_of(f)
        for _, name in includes(f):
            if not name.startswith("locotest/"):
                continue
            target = layer_of(ROOT / "cpp" / name)
            if target not in below[layer]:
                offenders.append(f"{f.relative_to(ROOT)} ({layer}) includes {name} ({target})")
            # an adapter includes no other adapter: only the generated registration sees them all
            if layer == "engines" and target == "engines":
                if Path(name).parts[2] != f.relative_to(ROOT).parts[3]:
                    offenders.append(f"{f.relative_to(ROOT)} includes another adapter's {name}")
    assert not offenders, "\n".join(offenders)


def test_only_adapters_are_compiled_with_an_engine_include_path():
    found = sorted(glob.glob(str(ROOT / "build" / "*" / "compile_commands.json")))
    if not found:
        pytest.skip("no build tree with compile_commands.json (make install writes one under build/)")
    allowed = ("/eigen3", "/pybind11/include", "/include/python3", str(ROOT / "cpp"), str(ROOT / "bindings"))
    offenders = []
    for entry in json.loads(Path(found[-1]).read_text()):
        f = Path(entry["file"])
        try:
            rel = f.relative_to(ROOT).parts
        except ValueError:
            continue
        adapter = (len(rel) > 4 and rel[:3] == ("cpp", "locotest", "engines")) or rel[0] == "examples"
        if adapter:
            continue
        for path in re.findall(r"(?:-I|-isystem\s+)(\S+)", entry["command"]):
            if not any(a in path for a in allowed):
                offenders.append(f"{'/'.join(rel)} is compiled with -I{path}")
    assert not offenders, "a layer above the adapters sees an engine's include path:\n" + "\n".join(offenders)


def test_the_checks_catch_a_stray_engine_include(tmp_path, monkeypatch):
    # the allow-list rejects any SDK, known or not
    for name in ("ode/ode.h", "btBulletDynamicsCommon.h", "mujoco/mujoco.h", "dart/dart.hpp", "PxPhysicsAPI.h"):
        std = "/" not in name and "." not in name
        assert not (std or ALLOWED.match(name)), name
