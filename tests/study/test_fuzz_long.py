"""The fuzzer's long run: about 1,000 cases, a quarter of each kind, every seed on every built-in engine
(tests/api/test_fuzz.py runs its smoke cases in `make test`)."""
import locotest
from helpers import load_tool

fuzz = load_tool("fuzz")
BUILT_IN = [e for e in locotest.engines() if locotest.engine_info(e)["origin"] == "built in"]


def test_fuzz_1000_cases():
    s = fuzz.fuzz(fuzz.make_cases(1000, list(fuzz.KINDS), BUILT_IN), workers=2, timeout=120, progress=False)
    assert s["cases"] >= 900
    failures = "\n".join(f"{f['what']}: {fuzz.describe(f['input'])}: {f['detail']}" for f in s["failures"])
    assert not s["failures"], failures
