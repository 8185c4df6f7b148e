"""The engine-neutral code never includes an engine header."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENGINE_INCLUDE = re.compile(r'#\s*include\s*[<"](ode/|btBullet|Bullet|LinearMath/|BulletDynamics/|mujoco/)')


def test_core_and_controller_include_no_engine_header():
    offenders = []
    for folder in ("cpp/locotest/core", "cpp/locotest/controller", "cpp/locotest/engine"):
        for f in (ROOT / folder).rglob("*"):
            if f.suffix in (".h", ".cc") and ENGINE_INCLUDE.search(f.read_text()):
                offenders.append(str(f.relative_to(ROOT)))
    assert not offenders, f"engine headers included in engine-neutral code: {offenders}"


def test_only_adapters_include_engine_headers():
    for f in (ROOT / "cpp").rglob("*"):
        if f.suffix in (".h", ".cc") and ENGINE_INCLUDE.search(f.read_text()):
            assert "engines" in f.relative_to(ROOT).parts, f
