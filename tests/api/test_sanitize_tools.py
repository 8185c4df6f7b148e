"""The cheap parts of tools/sanitize.sh (`make sanitize`, `make sanitize-thread`; the sanitized build itself takes
tens of minutes and is run by hand before a change to C++ is resolved, README's Tests section)."""
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PLUGIN_DIR = ROOT / "tools" / "sanitizer_python"


def test_the_last_test_plugin_names_the_test_an_interpreter_died_in(tmp_path):
    (tmp_path / "test_dies.py").write_text("import os\n\ndef test_fine():\n    pass\n\n"
                                           "def test_dies():\n    os._exit(1)\n\ndef test_never_run():\n    pass\n")
    last = tmp_path / "last"
    env = dict(os.environ, PYTHONPATH=str(PLUGIN_DIR), LOCOTEST_LAST_TEST=str(last))
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "pytest_last_test",
                        "test_dies.py"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    assert last.read_text() == "running test_dies.py::test_dies\n"


def test_the_last_test_plugin_marks_a_session_that_ended(tmp_path):
    (tmp_path / "test_fails.py").write_text("def test_fails():\n    assert False\n")
    last = tmp_path / "last"
    env = dict(os.environ, PYTHONPATH=str(PLUGIN_DIR), LOCOTEST_LAST_TEST=str(last))
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "pytest_last_test",
                        "test_fails.py"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    assert last.read_text() == "finished 1\n"


def test_the_script_names_no_engine():
    # the wheels' libraries are found from each engine folder's own run path, its suppressions from its own
    # tsan.supp: no engine, wheel or library name in the script's commands (its comments may give examples)
    engines = [d.name for d in (ROOT / "cpp" / "locotest" / "engines").iterdir() if d.is_dir()]
    names = set(engines) | {"sapien", "libsapien", "libmujoco", "bullet", "dart", "ode"}
    code = [line.split("#", 1)[0] for line in (ROOT / "tools" / "sanitize.sh").read_text().splitlines()
            if not line.lstrip().startswith("#")]
    found = {n for n in names for line in code if re.search(rf"\b{re.escape(n)}\b", line)}
    assert not found, f"tools/sanitize.sh names {sorted(found)} in its commands"
