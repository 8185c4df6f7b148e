"""The committed type stubs match the built extensions."""
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("pybind11-stubgen") is None and
                    not (Path(sys.executable).parent / "pybind11-stubgen").exists(),
                    reason="pybind11-stubgen is not installed")
@pytest.mark.parametrize("module", ["_core", "_testing"])
def test_stubs_match_the_extension(module, tmp_path):
    if importlib.util.find_spec(f"locotest.{module}") is None:
        pytest.skip(f"locotest.{module} is not built")
    exe = shutil.which("pybind11-stubgen") or str(Path(sys.executable).parent / "pybind11-stubgen")
    subprocess.run([exe, f"locotest.{module}", "-o", str(tmp_path)], check=True, capture_output=True)
    fresh = (tmp_path / "locotest" / f"{module}.pyi").read_text()
    committed = (ROOT / "python" / "locotest" / f"{module}.pyi").read_text()
    assert fresh == committed, f"python/locotest/{module}.pyi is stale: run tools/make_stubs.sh"
