"""The fuzzer (tools/fuzz.py) in the suite: mutated character and controller files and hostile numbers at the
API, every case in a worker process on every engine. A crash, a hang, a file answered with anything but
locotest's own ValueError or a clean run, or two engines disagreeing on a file, fails the test with the inputs
to replay (`python tools/fuzz.py --replay KIND:SEED:ENGINE`). The study tier runs 1,000 cases (tests/study/test_fuzz_long.py), `make fuzz` 10,000."""
import pytest

import locotest
from helpers import load_tool

fuzz = load_tool("fuzz")

# the engines a fresh worker process has: the built-in ones (a plugin or a Python engine that another test
# registered in this process is not registered in the fuzzer's workers)
BUILT_IN = [e for e in locotest.engines() if locotest.engine_info(e)["origin"] == "built in"]


def _report(s):
    return "\n".join(f"{f['what']}: {fuzz.describe(f['input'])}: {f['detail']}\n{f.get('stderr', '')[-400:]}"
                     for f in s["failures"])


def test_the_driver_reports_a_crash_and_a_hang_and_goes_on():
    cases = [["selftest-crash", 0, "ode"], ["character", 1, "ode"], ["selftest-hang", 0, "ode"],
             ["character", 2, "ode"]]
    s = fuzz.fuzz(cases, workers=1, timeout=5, progress=False)
    what = sorted((f["what"], f["input"][0]) for f in s["failures"])
    assert what == [("crash", "selftest-crash"), ("hang", "selftest-hang")], _report(s)
    assert "SIGABRT" in next(f["detail"] for f in s["failures"] if f["what"] == "crash")
    # the cases after each failure still ran
    assert s["answers"].get("crash") == 1 and s["answers"].get("hang") == 1
    assert sum(v for k, v in s["answers"].items() if k not in ("crash", "hang")) == 2


def test_the_mutator_is_seeded():
    assert fuzz.file_case("character", 7) == fuzz.file_case("character", 7)
    assert fuzz.file_case("character", 7)[0] != fuzz.file_case("character", 8)[0]
    assert fuzz.api_program(3, "ode") == fuzz.api_program(3, "ode")


@pytest.mark.parametrize("kind", ["character", "controller"])
def test_fuzz_smoke_files(kind):
    # a few seeds of each file kind on every engine (make test; the sanitizer runs use it)
    s = fuzz.fuzz(fuzz.make_cases(12 * len(BUILT_IN), [kind], BUILT_IN, seed0=10_000),
                  workers=2, timeout=120, progress=False)
    assert not s["failures"], _report(s)


def test_fuzz_smoke_api():
    s = fuzz.fuzz(fuzz.make_cases(8 * len(BUILT_IN), ["api"], BUILT_IN, seed0=10_000),
                  workers=2, timeout=120, progress=False)
    assert not s["failures"], _report(s)


def test_fuzz_smoke_recordings():
    # recording files (truncated, bytes flipped, arrays and meta mutated): refused with a ValueError naming the
    # file, or accepted and taken by every consumer
    s = fuzz.fuzz(fuzz.make_cases(40, ["recording"], ["ode", "mujoco"], seed0=20_000),
                  workers=2, timeout=120, progress=False)
    assert not s["failures"], _report(s)
    assert s["answers"].get("rejected", 0) > 20 and s["answers"].get("accepted", 0) >= 1, s["answers"]
