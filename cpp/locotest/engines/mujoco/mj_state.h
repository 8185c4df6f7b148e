// The mujoco adapter's state mapping: body states (CM frames, world velocities) to and from qpos/qvel, and
// the ground contacts of each character.
#pragma once

#include <mujoco/mujoco.h>

#include <vector>

#include "locotest/engines/mujoco/mj_character.h"

namespace locotest::mj {

/// qpos and qvel of character ch for the body states in[] (one per body): the root's free joint (or, for a
/// fixed root, its welded body_pos/body_quat in m), each ball joint's relative rotation, each hinge chain's
/// coordinates and the least-squares rates that best give the relative angular velocity.
void write_state(mjModel* m, mjData* d, const MjCharacter& ch, const BodyState* in);

/// The body states of ch (one per body) from MuJoCo's positions and velocities (after kinematics).
void read_bodies(const mjModel* m, const mjData* d, const MjCharacter& ch, BodyState* out);

/// Every character's ground contacts of the last step (point and force on the character, world frame).
void read_contacts(const mjModel* m, const mjData* d, const std::vector<int>& geom_char,
                   const std::vector<int>& geom_body, std::vector<MjCharacter>& chars);

}  // namespace locotest::mj
