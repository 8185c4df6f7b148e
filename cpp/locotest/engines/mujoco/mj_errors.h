// MuJoCo's errors and warnings in the mujoco adapter: a MuJoCo error never unwinds C++ through C frames.
#pragma once

#include <mujoco/mujoco.h>

namespace locotest::mj {

/// Installs the adapter's MuJoCo log handler, once per process (every guarded call makes sure): errors jump back
/// to the guard, warnings and info are kept off stdout (the Python bindings use their own per-thread handler).
void install_handlers();

/// Runs fn(arg) with MuJoCo errors caught; false when MuJoCo raised one (last_error() says which). fn must be a
/// plain function calling MuJoCo only: a longjmp out of it skips its frame, so it must hold nothing with a
/// destructor.
bool guarded(void (*fn)(void*), void* arg);

/// The message of this thread's last MuJoCo error.
const char* last_error();
/// The message of this thread's last MuJoCo warning (the counts live in mjData::warning).
const char* last_warning();

// The MuJoCo calls the adapter makes, each guarded; false on a MuJoCo error.
bool guarded_step(const mjModel* m, mjData* d);
bool guarded_forward(const mjModel* m, mjData* d);
/// Positions and velocities of every body for the current qpos/qvel, without collision or constraint solving.
bool guarded_refresh(const mjModel* m, mjData* d);
/// *out is the compiled model, or null when the compiler rejected the spec (mjs_getError says why).
bool guarded_compile(mjSpec* spec, mjModel** out);
bool guarded_make_data(const mjModel* m, mjData** out);

}  // namespace locotest::mj
