"""The stepping loop allocates nothing: every malloc-family call of the process is counted (a small shim put in
front of the C library with LD_PRELOAD, built here with the C compiler) while a warmed-up world steps, on every
engine, on one thread and on two. A recording grows its buffers once per `step` call, before the loop, never per
frame; `step_worlds` allocates per call, never per step."""
import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

# builds an allocation-counting shim and steps every engine under it in a subprocess
pytestmark = pytest.mark.slow

SHIM = r"""
#include <errno.h>
#include <stddef.h>
extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);
extern void __libc_free(void*);
static long calls;
static void count(void) { __atomic_add_fetch(&calls, 1, __ATOMIC_RELAXED); }
void* malloc(size_t s) { count(); return __libc_malloc(s); }
void* calloc(size_t a, size_t b) { count(); return __libc_calloc(a, b); }
void* realloc(void* p, size_t s) { count(); return __libc_realloc(p, s); }
void* memalign(size_t a, size_t s) { count(); return __libc_memalign(a, s); }
void* aligned_alloc(size_t a, size_t s) { count(); return __libc_memalign(a, s); }
int posix_memalign(void** out, size_t a, size_t s) {
  count();
  void* p = __libc_memalign(a, s);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) { __libc_free(p); }
long allocation_calls(void) { return __atomic_load_n(&calls, __ATOMIC_RELAXED); }
"""

PROBE = textwrap.dedent("""
    import ctypes, json, locotest
    calls = ctypes.CDLL(None).allocation_calls
    calls.restype = ctypes.c_long

    def during(f):
        a = calls()
        f()
        return calls() - a

    out = {"building": during(lambda: locotest.World("ode").add_character("bipv3", controller="normal"))}
    for e in locotest.engines():
        for threads in (1, 2):
            w = locotest.World(e, threads=threads)
            for i in range(threads):
                w.add_character("bipv3", controller="normal", offset=(3.0 * i, 0.0, 0.0))
            w.step(2000)
            out[f"{e}/{threads}"] = [during(lambda: w.step(2000)), during(lambda: w.step(6000))]
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    w.record(c, hz=30)
    w.step(2000)
    out["recording"] = during(lambda: w.step(20000))
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    w.step(2000)
    w.push(c, "torso", force=(100.0, 0.0, 0.0), duration=0.2)
    out["push"] = during(lambda: w.step(2000))
    ws = [locotest.World("ode-quick") for _ in range(3)]
    for x in ws:
        x.add_character("bipv3", controller="normal")
    locotest.step_worlds(ws, 2000)
    out["step_worlds"] = [during(lambda: locotest.step_worlds(ws, 2000)), during(lambda: locotest.step_worlds(ws, 6000))]
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def counts(tmp_path_factory):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None or not sys.platform.startswith("linux"):
        pytest.skip("needs a C compiler and glibc to count allocations")
    d = tmp_path_factory.mktemp("alloc")
    (d / "shim.c").write_text(SHIM)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", str(d / "shim.c"), "-o", str(d / "libshim.so")], check=True)
    env = dict(os.environ, LD_PRELOAD=str(d / "libshim.so"))
    r = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_the_counter_sees_allocations(counts):
    assert counts["building"] > 100  # building a world allocates plenty: the shim is really in front


def test_stepping_allocates_nothing(counts):
    for key in (k for k in counts if "/" in k):
        assert counts[key] == [0, 0], f"{key}: allocations in 2000 and 6000 steps"


def test_a_recording_grows_once_per_call_not_per_frame(counts):
    # 20,000 steps record 300 frames; the buffers (12 arrays) are reserved once, before the loop
    assert counts["recording"] <= 12


def test_pushes_allocate_nothing(counts):
    assert counts["push"] == 0


def test_step_worlds_allocates_per_call_not_per_step(counts):
    few, many = counts["step_worlds"]
    assert few == many and few < 50
