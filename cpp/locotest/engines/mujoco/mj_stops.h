// ODE's soft stops of a ball joint (its Euler motor's), applied by the mujoco adapter as torques before each step.
#pragma once

#include <mujoco/mujoco.h>

#include <vector>

#include "locotest/engines/mujoco/mj_character.h"
#include "locotest/engines/mujoco/mj_options.h"

namespace locotest::mj {

/// The stops of ball joint j: per Cardan coordinate its limits, active unless both lie beyond +-pi, and the
/// joint's limit ERP and CFM.
SoftStops soft_stops_of(const CharacterModel& cm, int j);

/// ODE's soft Euler-motor stops, from the body states as ODE computes them: per Cardan coordinate phi_k
/// about its world axis u_k (swing1 in the parent, swing2 after phi0, twist in the child), beyond a stop
/// a torque k (stop - phi_k) - c (u_k . w_rel) with k = ERP/(dt CFM), c = (1 - ERP)/CFM that pushes back,
/// never pulls; +tau on the child, -tau on the parent, like the original's stop rows.
void apply_soft_stops(const std::vector<MjCharacter>& chars, const MjSettings& s, mjData* d, double dt);

}  // namespace locotest::mj
