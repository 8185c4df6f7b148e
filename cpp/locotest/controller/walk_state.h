// What the walking controller carries from one step to the next (WalkControllerState) and what its behaviour
// layer is asked for (WalkRequests): the state both halves, the BehaviourController and the PoseController,
// read and write, and that WalkController::state() and set_state() save and restore.
#pragma once

#include <array>
#include <vector>

#include "locotest/controller/trajectory.h"
#include "locotest/core/math.h"

namespace locotest {

/// What the behaviour layer is asked for (docs/controller.md#behaviour-plan). Set through WalkController's setters.
struct WalkRequests {
  double speed = 0.0;           ///< desired sagittal COM speed, m/s
  double sideways_speed = 0.0;  ///< desired coronal COM speed, m/s (+ = the character's left)
  double cycle_duration = 0.6;  ///< duration of one step, s; applied at the next stance change
  double step_width = 0.1;      ///< coronal step width, m; below 0.01 the width adjustment is off
  double heading = 0.0;         ///< requested heading, rad about +y (a turn request, docs/controller.md#turning)
  double step_height = 0.0;     ///< added to the swing height curve's middle knot, m
  double lean_sagittal = 0.0, lean_coronal = 0.0, twist = 0.0;  ///< upper-body pose, rad
  double knee_bend = 0.0;       ///< stance-knee offset, rad
  double duck_foot = 0.0;       ///< swing-leg plane rotation (duck-footedness), rad
};

/// Every quantity a WalkController carries from one step to the next. state() / set_state() save and
/// restore it exactly (and let tests put the controller into a recorded instant).
struct WalkControllerState {
  // finite-state machine (docs/controller.md#finite-state-machine-and-phase)
  int stance = 0;  ///< 0 left, 1 right
  double phase = 0.0;
  int cycle = 0;   ///< completed steps (stance changes)
  double state_duration = 0.6;

  // refreshed after every physics step (docs/controller.md#the-character-frame-d-and-v): heading frame H, COM, d, v
  Quat heading_frame = Quat::Identity();
  Vec3 com = Vec3::Zero(), com_velocity = Vec3::Zero(), d = Vec3::Zero(), v = Vec3::Zero();

  // swing foot (docs/controller.md#swing-foot-placement)
  Vec3 swing_start = Vec3::Zero();
  std::array<Knot, 2> swing_sagittal{}, swing_coronal{};
  std::array<Knot, 3> swing_height{};
  double coronal_com_offset = 0.0;

  // what the behaviour layer last wrote into the low-level controller (docs/controller.md#behaviour-plan)
  double desired_heading = 0.0;
  double desired_sagittal_speed = 0.0, desired_coronal_speed = 0.0;
  double leg_plane_angle = 0.0;

  // behaviour layer: requests and turning (docs/controller.md#turning)
  WalkRequests requests;
  double settled_heading = 0.0;  ///< final heading of the last completed turn
  bool turning = false, heading_pending = false;
  double pending_heading = 0.0;
  double turn_final = 0.0, turn_running = 0.0, turn_initial = 0.0, turn_angle = 0.0, body_twist = 0.0;
  Vec3 turn_v0 = Vec3::Zero(), turn_vf = Vec3::Zero();
  double turn_nominal_duration = 0.6;

  // per joint: strength last evaluated (a joint without a trajectory keeps it, docs/controller.md, Q16), and the rate
  // limit's memory (docs/controller.md#rate-limit)
  std::vector<double> strength;
  std::vector<Vec3> applied;
  bool has_applied = false;
};

}  // namespace locotest
