// What a joint's implicit drive is asked for (pd="engine"): the controller writes it, Engine::set_joint_drives
// takes it. Engine-neutral, so the controller needs no engine header.
#pragma once

#include <limits>

#include "locotest/core/math.h"

namespace locotest {

/// One joint's drive for the next step only, for an engine's own implicit PD (the controller's pd="engine"
/// mode, docs/controller.md#pd-modes). The engine applies to the child (the reaction to the parent) the torque
///   kp * e + kd * (target_velocity - w_r),  per child-frame axis,
/// where e is the rotation vector of q_r* target (q_r = q_p* q_c, the child-frame error the controller's PD law
/// uses) and w_r the child's angular velocity relative to the parent in the child frame, both taken at the end
/// of the step as far as the engine's drive is implicit (docs/engines.md says how far, per engine).
struct JointDrive {
  bool active = false;  ///< false: no drive on this joint this step
  Quat target = Quat::Identity();
  Vec3 target_velocity = Vec3::Zero();
  Vec3 kp = Vec3::Zero(), kd = Vec3::Zero();  ///< N m / rad and N m s / rad, per child-frame axis
  Vec3 torque_limit = Vec3::Constant(std::numeric_limits<double>::infinity());  ///< N m, per child-frame axis
};

}  // namespace locotest
