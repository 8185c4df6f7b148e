// What the mujoco adapter keeps per character: the MuJoCo ids of its bodies and joints, its soft stops, contacts.
#pragma once

#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/contact.h"

namespace locotest::mj {

struct HingeChain {
  int n = 0;                 ///< hinges: 1 hinge, 2 universal, 3 ball as a Cardan chain; 0 for a ball joint
  int qpos[3] = {-1, -1, -1};
  int dof[3] = {-1, -1, -1};
  Vec3 axis[3];              ///< in the identity pose (parent = child = world axes)
  int ball_qpos = -1, ball_dof = -1;  ///< a MuJoCo ball joint
};

/// The soft stops of one ball joint, ODE style: per Cardan coordinate a spring-damper acting only past a stop.
struct SoftStops {
  int joint = -1;
  bool active[3] = {false, false, false};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  double erp = 0.2, cfm = 0.1;
  /// Sum of the excursions of phi beyond the active stops (0 inside them).
  double violation(const Vec3& phi) const;
};

struct MjCharacter {
  CharacterModel model;
  bool fixed = false;
  std::vector<int> body;  ///< MuJoCo body id per character body
  int root_qpos = -1, root_dof = -1;
  std::vector<HingeChain> joints;
  std::vector<SoftStops> stops;
  std::vector<Contact> contacts;
};

/// Which coordinates of joint_coordinates() each hinge of the joint's chain takes, in chain order: *n hinges
/// about axes[k] (identity pose), hinge k taking coordinate coord[k].
void chain_layout(const Joint& j, const CharacterQuirks& q, int* n, Vec3 axes[3], int coord[3]);

}  // namespace locotest::mj
