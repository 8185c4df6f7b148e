// The mujoco adapter's options, declared once (name, type, default, range, doc) in one table.
#pragma once

#include <string>

#include "locotest/engine/options.h"

namespace locotest::mj {

// every figure is a default an option can change; docs/engines.md (## mujoco) gives the reasons
struct MjSettings {
  double gravity;
  std::string integrator, solver, cone;
  long iterations, ls_iterations;
  double tolerance, friction, contact_mass, contact_timeconst, contact_dampratio;
  double contact_dmin, contact_dmax, contact_width, contact_midpoint, contact_power;
  double limit_timeconst, limit_dampratio, limit_dmin, limit_dmax, limit_width;
  std::string ball_joint, cardan_branch, stop_axes;
  double armature;
};

const OptionTable<MjSettings>& mujoco_options();

/// "MuJoCo <version>": the version this adapter was built against.
std::string mujoco_library();

}  // namespace locotest::mj
