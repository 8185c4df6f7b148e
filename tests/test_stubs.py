"""The committed type stubs match the built extension."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("pybind11-stubgen") is None and
                    not (Path(sys.executable).parent / "pybind11-stubgen").exists(),
                    reason="pybind11-stubgen is not installed")
def test_stubs_match_the_extension(tmp_path):
    exe = shutil.which("pybind11-stubgen") or str(Path(sys.executable).parent / "pybind11-stubgen")
    subprocess.run([exe, "locotest._core", "-o", str(tmp_path)], check=True, capture_output=True)
    fresh = (tmp_path / "locotest" / "_core.pyi").read_text()
    committed = (ROOT / "python" / "locotest" / "_core.pyi").read_text()
    assert fresh == committed, "python/locotest/_core.pyi is stale: run tools/make_stubs.sh"
