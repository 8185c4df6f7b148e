// MuJoCo adapter: the character as a MuJoCo body tree built with mjSpec, one mjModel for all characters.
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// "mujoco": MuJoCo from the pinned PyPI wheel, linked from C++. Its options (integrator, solver, cone,
/// iterations, contact and limit softness, ...) are declared once in mj_options.cc; docs/engines.md lists them.
EngineDescription describe_mujoco_engine();

}  // namespace locotest
