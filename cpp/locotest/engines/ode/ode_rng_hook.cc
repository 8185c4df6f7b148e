// A per-thread random stream for ODE's quickstep, so that ode-quick worlds can step in parallel.
//
// dWorldQuickStep shuffles its constraint rows with dRandInt, which draws from one process-wide seed.
// Worlds stepped at the same time on several threads would then interleave their draws, and their motion
// would depend on thread timing. This small library is loaded before the extension (RTLD_GLOBAL, see
// locotest/__init__.py) and defines dRandInt itself, so ODE's own calls land here: while a thread has a
// seed bound (locotest_ode_rng_bind), the draw advances that seed; otherwise it advances ODE's global seed
// through dRand, exactly as ODE does. The adapter checks, before relying on it, that the draws equal ODE's
// dRandInt bit for bit (locotest_ode_rng_selfcheck) and that quickstep really calls here; when either fails
// it falls back to a lock around the whole quickstep.
#include <ode/ode.h>

#include <dlfcn.h>

#include <cstdint>

namespace {

// one thread-local block, so that a draw looks its thread's data up once
struct ThreadStream {
  unsigned long* seed = nullptr;
  unsigned long draws = 0;
};
thread_local ThreadStream t_stream;

// ODE's generator: a 32-bit linear congruential step
inline uint32_t next_value(uint32_t s) { return s * 1664525u + 1013904223u; }

// ODE's mapping of a 32-bit draw onto [0, n): fold the high bits down to as many as n needs, then scale
inline int fold(uint32_t r, uint32_t n) {
  if (n > 0x10000u) return int((uint64_t(r) * n) >> 32);
  r ^= r >> 16;
  if (n > 0x100u) return int(((r & 0xffffu) * n) >> 16);
  r ^= r >> 8;
  if (n > 0x10u) return int(((r & 0xffu) * n) >> 8);
  r ^= r >> 4;
  if (n > 4u) return int(((r & 0xfu) * n) >> 4);
  r ^= r >> 2;
  if (n > 2u) return int(((r & 0x3u) * n) >> 2);
  r ^= r >> 1;
  return int(((r & 0x1u) * n) >> 1);
}

using RandIntFn = int (*)(int);

RandIntFn ode_rand_int() {
  // ODE's own dRandInt, the next definition after this library's
  static RandIntFn f = reinterpret_cast<RandIntFn>(dlsym(RTLD_NEXT, "dRandInt"));
  return f;
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) int dRandInt(int n) {
  ThreadStream& t = t_stream;
  if (t.seed) {
    const uint32_t r = next_value(uint32_t(*t.seed));
    *t.seed = r;
    ++t.draws;
    return fold(r, uint32_t(n));
  }
  return fold(uint32_t(dRand()), uint32_t(n));
}

/// Binds the calling thread's draws to *seed (nullptr: back to ODE's global seed); returns the previous one.
__attribute__((visibility("default"))) unsigned long* locotest_ode_rng_bind(unsigned long* seed) {
  unsigned long* previous = t_stream.seed;
  t_stream.seed = seed;
  return previous;
}

/// Draws made on the calling thread from a bound seed, since the thread started.
__attribute__((visibility("default"))) unsigned long locotest_ode_rng_draws() { return t_stream.draws; }

/// 1 when this library's draws equal ODE's dRandInt for a spread of seeds and ranges. Uses ODE's global
/// seed (restored after): call it while no world steps.
__attribute__((visibility("default"))) int locotest_ode_rng_selfcheck() {
  RandIntFn real = ode_rand_int();
  if (!real || real == &dRandInt) return 0;
  const unsigned long saved = dRandGetSeed();
  static const int ranges[] = {0, 1, 2, 3, 4, 5, 7, 16, 17, 100, 256, 257, 1000, 65536, 65537, 1 << 20, 0x7fffffff};
  int ok = 1;
  uint32_t s = 12345u;
  for (int k = 0; k < 200 && ok; ++k) {
    for (int n : ranges) {
      s = next_value(s) ^ uint32_t(k);
      dRandSetSeed(s);
      const int want = real(n);
      const unsigned long after = dRandGetSeed();
      unsigned long mine = s;
      unsigned long* previous = locotest_ode_rng_bind(&mine);
      const int got = dRandInt(n);
      locotest_ode_rng_bind(previous);
      if (got != want || uint32_t(mine) != uint32_t(after)) {
        ok = 0;
        break;
      }
    }
  }
  dRandSetSeed(saved);
  return ok;
}

}  // extern "C"
