// MuJoCo adapter: the character as a MuJoCo body tree built with mjSpec, one mjModel for all characters.
#pragma once

#include <memory>

#include "locotest/engine/engine.h"

namespace locotest {

/// Creates the "mujoco" engine (MuJoCo from the pinned PyPI wheel, linked from C++).
/// @param options integrator, solver, cone, iterations, tolerance, contact and limit softness, ...
///        (`options()` of the result lists every one with its value; docs/engines.md explains the defaults)
/// @throws std::invalid_argument for an unknown or ill-typed option, or a value out of range
std::unique_ptr<Engine> make_mujoco_engine(const OptionMap& options);

}  // namespace locotest
