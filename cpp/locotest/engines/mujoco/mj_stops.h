// ODE's soft stops of a ball joint (its Euler motor's), applied by the mujoco adapter as torques before each step.
#pragma once

#include <mujoco/mujoco.h>

#include <vector>

#include "locotest/engines/mujoco/mj_character.h"
#include "locotest/engines/mujoco/mj_options.h"

namespace locotest::mj {

/// ODE's soft Euler-motor stops of every ball joint (soft_ball_stop_torque in core/soft_stops.h), from the
/// body states as ODE computes them, added to xfrc_applied: +tau on the child, -tau on the parent.
void apply_soft_stops(const std::vector<MjCharacter>& chars, const MjSettings& s, mjData* d, double dt);

}  // namespace locotest::mj
