// The original's soft ball-joint stops (ODE's Euler motor with stop ERP and CFM) as the torques an engine
// without that motor applies itself (the reduced-coordinate adapters: mujoco, dart), and the hinge chain a
// joint becomes in reduced coordinates. Engine-neutral: Eigen and the character model only.
#pragma once

#include "locotest/core/character_model.h"

namespace locotest {

/// The stops of one ball joint on its three Cardan coordinates (joint_coordinates()).
struct SoftBallStops {
  int joint = -1;
  bool active[3] = {false, false, false};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  double erp = 0.2, cfm = 0.1;
  /// Sum of the excursions of phi beyond the active stops (0 inside them).
  double violation(const Vec3& phi) const;
};

/// The stops of ball joint `j` (joint_coordinate_limits, the character's stop ERP and CFM); an axis whose
/// range covers [-pi, pi] has none.
SoftBallStops soft_ball_stops(const CharacterModel& m, int j);

/// The stop torque of one ball joint, world frame: +tau on the child, -tau on the parent. Beyond a stop, per
/// Cardan coordinate phi_k, k (stop - phi_k) - c phi_k' with k = ERP/(dt CFM), c = (1 - ERP)/CFM, pushing
/// back and never pulling. `nearest_branch`: read the Cardan triple nearer the stops (no kick across the
/// singularity); `gradient`: along each coordinate's gradient (conservative, capped near the singularity),
/// else along the motor axes as ODE's rows. @returns false (and leaves tau alone) inside the stops
bool soft_ball_stop_torque(const CharacterModel& m, const SoftBallStops& st, const Quat& parent, const Quat& child,
                           const Vec3& w_rel, double dt, bool nearest_branch, bool gradient, Vec3* tau);

/// Which coordinates of joint_coordinates() each hinge of the joint's chain takes, in chain order: *n hinges
/// about axes[k] (identity pose), hinge k taking coordinate coord[k] (a ball joint: its Cardan chain).
void hinge_chain_layout(const Joint& j, const CharacterQuirks& q, int* n, Vec3 axes[3], int coord[3]);

}  // namespace locotest
