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
    for e in locotest.engines():
        # walking onto the editor's staircase: contacts with terrain pieces come and go while it is measured
        w = locotest.World(e, terrain=locotest.terrain.staircase(distance=0.6))
        w.add_character("instant", controller="normal")
        w.step(1000)
        out[f"terrain {e}"] = during(lambda: w.step(4000))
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
    # the stable PD's dynamics (the reduced model, its matrices and their LU) are laid out when the mode is set
    w = locotest.World("ode", dt=0.002)
    w.add_character("instant", controller="normal", pd="stable")
    w.step(500)
    out["stable pd"] = during(lambda: w.step(1500))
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


# engines whose library allocates inside its own step function: the most calls per step and character allowed,
# and why (the adapter's code around it allocates nothing)
LIBRARY_ALLOCATES = {
    "dart": (1000, "DART 6.12's World::step builds its collision result, constraint objects and LCP matrices "
                   "afresh every step (measured: 872 calls per step per walking bipv3, 396 in the air)"),
    "physx": (0.05, "PhysX 5.3's broad phase grows its lists of created and deleted pairs on the heap in a step in "
                    "which the bounds of two limbs of one character begin or cease to overlap (measured: 40 calls in "
                    "2000 steps of a walking bipv3 with the default sweep and prune, from AABBManager::"
                    "processBPCreatedPair and processBPDeletedPair; with box pruning, SAPIEN's choice, 1 more every step)"),
    "physx-articulation": (0.05, "the same broad phase as physx (measured: 31 calls in 2000 steps)"),
}


# engines written in Python, whose own code allocates as Python does (so the attributing test below, which
# tells a C++ library's allocations from ours, does not apply to them): the most calls per step, and why
PYTHON_ENGINES_ALLOCATE = {
    "drake": (2500, "an engine written in Python: pydrake returns new objects and arrays for every pose, velocity and "
                    "contact result it is asked for, and the engine's numpy adds temporaries (measured: 1,696 calls per "
                    "step of a walking bipv3, 1,828 on the staircase); the C++ controller around it allocates nothing"),
}


def _allowed(engine):
    return LIBRARY_ALLOCATES.get(engine) or PYTHON_ENGINES_ALLOCATE.get(engine)


def test_stable_pd_allocates_nothing(counts):
    assert counts["stable pd"] == 0


def test_stepping_allocates_nothing(counts):
    for key in (k for k in counts if "/" in k):
        engine, threads = key.split("/")
        if _allowed(engine):
            most = _allowed(engine)[0] * int(threads)
            assert counts[key][0] <= most * 2000 and counts[key][1] <= most * 6000, f"{key}: {counts[key]}"
        else:
            assert counts[key] == [0, 0], f"{key}: allocations in 2000 and 6000 steps"


# on terrain, the most calls in the 4000 steps measured, and why
TERRAIN_ALLOCATES = {
    "bullet": (200, "Bullet's library allocates as the character meets the terrain boxes, pairs of bodies it had not "
                    "touched before (measured: 37 calls in 4000 steps onto the staircase, every one of them from "
                    "inside Bullet by the attributing counter below, none from our code; 0 on the flat ground)"),
    "physx": (500, "PhysX's broad phase grows its lists of created and deleted pairs in a step in which a limb's bounds "
                   "begin or cease to overlap a terrain piece's, as they do step after step on stairs (measured: 209 "
                   "calls in 4000 steps onto the staircase)"),
    "physx-articulation": (500, "as physx"),
}


def test_stepping_on_terrain_allocates_nothing(counts):
    for key in (k for k in counts if k.startswith("terrain ")):
        engine = key.split()[1]
        if engine in TERRAIN_ALLOCATES:
            assert counts[key] <= TERRAIN_ALLOCATES[engine][0], f"{key}: {counts[key]}"
        elif _allowed(engine):
            assert counts[key] <= _allowed(engine)[0] * 4000, f"{key}: {counts[key]}"
        else:
            assert counts[key] == 0, f"{key}: {counts[key]} allocations in 4000 steps"


def test_a_recording_grows_once_per_call_not_per_frame(counts):
    # 20,000 steps record 300 frames; the buffers (one per array, grf_mean's included) are reserved once, before
    # the loop, and each step's ground force is summed into fixed members
    from locotest.recording_file import FIELDS, OPTIONAL_FIELDS
    assert counts["recording"] <= len(FIELDS) + len(OPTIONAL_FIELDS) == 13


def test_pushes_allocate_nothing(counts):
    assert counts["push"] == 0


def test_step_worlds_allocates_per_call_not_per_step(counts):
    few, many = counts["step_worlds"]
    assert few == many and few < 50


# The same counter, each call attributed to the first frame of its stack outside the C and C++ runtimes: the
# extension (our code: World, controller, adapter) or a library (the engine's). For an engine whose library
# allocates while stepping, ours must still be zero.
WHO_SHIM = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <execinfo.h>
#include <stddef.h>
#include <string.h>
extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);
extern void __libc_free(void*);
static long calls, ours, library, other;
static __thread int inside;
static int tracing;
void trace(int on) { __atomic_store_n(&tracing, on, __ATOMIC_RELAXED); }
static int skip(const char* f) {
  return strstr(f, "libc.so") || strstr(f, "libstdc++") || strstr(f, "libwho.so") || strstr(f, "libgcc");
}
static void count(void) {
  __atomic_add_fetch(&calls, 1, __ATOMIC_RELAXED);
  if (inside || !__atomic_load_n(&tracing, __ATOMIC_RELAXED)) return;
  inside = 1;
  void* fr[24];
  int n = backtrace(fr, 24);
  int kind = 3;
  for (int i = 1; i < n; ++i) {
    Dl_info d;
    if (!dladdr(fr[i], &d) || !d.dli_fname) continue;
    if (skip(d.dli_fname)) continue;
    if (strstr(d.dli_fname, "_core")) kind = 1;
    else kind = 2;
    break;
  }
  __atomic_add_fetch(kind == 1 ? &ours : kind == 2 ? &library : &other, 1, __ATOMIC_RELAXED);
  inside = 0;
}
void* malloc(size_t s) { count(); return __libc_malloc(s); }
void* calloc(size_t a, size_t b) { count(); return __libc_calloc(a, b); }
void* realloc(void* p, size_t s) { count(); return __libc_realloc(p, s); }
void* memalign(size_t a, size_t s) { count(); return __libc_memalign(a, s); }
void* aligned_alloc(size_t a, size_t s) { count(); return __libc_memalign(a, s); }
int posix_memalign(void** out, size_t a, size_t s) { count(); void* p = __libc_memalign(a, s); if (!p) return ENOMEM; *out = p; return 0; }
void free(void* p) { __libc_free(p); }
long alloc_ours(void) { return ours; }
long alloc_library(void) { return library; }
long alloc_other(void) { return other; }
"""

WHO_PROBE = textwrap.dedent("""
    import ctypes, json, sys, locotest
    lib = ctypes.CDLL(None)
    f = [getattr(lib, n) for n in ("alloc_ours", "alloc_library", "alloc_other")]
    for x in f:
        x.restype = ctypes.c_long
    out = {}
    for e in sys.argv[1:]:
        w = locotest.World(e)
        w.add_character("bipv3", controller="normal")
        w.step(1200)  # past the first steps of walking, feet on the ground
        a = [x() for x in f]
        lib.trace(1)  # each call traced costs a backtrace
        w.step(100)
        lib.trace(0)
        out[e] = [g() - y for g, y in zip(f, a)]
    print(json.dumps(out))
""")


def test_an_engine_library_that_allocates_does_so_alone(tmp_path):
    engines = [e for e in LIBRARY_ALLOCATES if e in __import__("locotest").engines()]
    cc = shutil.which("gcc") or shutil.which("cc")
    if not engines or cc is None or not sys.platform.startswith("linux"):
        pytest.skip("needs an engine whose library allocates, a C compiler and glibc")
    (tmp_path / "who.c").write_text(WHO_SHIM)
    subprocess.run([cc, "-O2", "-shared", "-fPIC", str(tmp_path / "who.c"), "-o", str(tmp_path / "libwho.so"), "-ldl"],
                   check=True)
    env = dict(os.environ, LD_PRELOAD=str(tmp_path / "libwho.so"))
    r = subprocess.run([sys.executable, "-c", WHO_PROBE, *engines], env=env, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    counts = json.loads(r.stdout.strip().splitlines()[-1])
    for e in engines:
        ours, library, other = counts[e]
        assert library > 0, f"{e}: the attributing counter saw none of the library's allocations"
        assert ours == 0 and other == 0, f"{e}: {ours} allocations from our code, {other} unattributed, in 100 steps"
