// What the mujoco adapter keeps per character: the MuJoCo ids of its bodies and joints, its soft stops, contacts.
#pragma once

#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/soft_stops.h"
#include "locotest/core/contact.h"
#include "locotest/engine/engine.h"

namespace locotest::mj {

struct HingeChain {
  int n = 0;                 ///< hinges: 1 hinge, 2 universal, 3 ball as a Cardan chain; 0 for a ball joint
  int qpos[3] = {-1, -1, -1};
  int dof[3] = {-1, -1, -1};
  Vec3 axis[3];              ///< in the identity pose (parent = child = world axes)
  int ball_qpos = -1, ball_dof = -1;  ///< a MuJoCo ball joint
};

/// The soft stops of one ball joint, ODE style (core/soft_stops.h).
using SoftStops = SoftBallStops;

struct MjCharacter {
  CharacterModel model;
  bool fixed = false;
  std::vector<int> body;  ///< MuJoCo body id per character body
  int root_qpos = -1, root_dof = -1;
  std::vector<HingeChain> joints;
  std::vector<SoftStops> stops;
  std::vector<Contact> contacts;
  std::vector<JointDrive> drives;  ///< this step's implicit drives (set_joint_drives), while driven
  bool driven = false;
};



}  // namespace locotest::mj
