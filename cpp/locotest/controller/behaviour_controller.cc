// BehaviourController: the behaviour half of the walking controller, which plans each step from the requests
// and the state the last post-step refreshed, and writes the plan where the PoseController reads it.
#include "locotest/controller/behaviour_controller.h"

#include <algorithm>
#include <cmath>

#include "locotest/controller/control_math.h"

namespace locotest {
namespace {

// built-in constants of the original behaviour layer (docs/controller.md#one-step-in-order)
constexpr double kBehaviourDt = 0.0005;  // docs/controller.md, Q13: the behaviour layer is always told this dt
constexpr double kLookAhead = PoseController::kLookAhead;  // docs/controller.md, Q13: the IK's look-ahead
// inverted-pendulum step and its adjustments (docs/controller.md#speed-and-width-adjustments)
constexpr double kSpeedStepDivisor = 20.0;
constexpr double kLegLength = 1.0, kStepClampFraction = 0.4;
constexpr double kMinStepWidth = 0.01;
constexpr Knot kWidthOffsetCurve[2] = {{0.05, 0.0}, {0.075, 0.5}};
// blending from the start position and leg-crossing avoidance (docs/controller.md#leg-crossing-avoidance)
constexpr double kSwingStartRefreshPhase = 0.01;
constexpr double kCrossingMaxPhase = 0.8, kCrossingMaxPanic = 0.5, kCrossingDistance = 0.02;
constexpr double kViaMedialOffset = 0.05, kSafetyRayLength = 100.0, kViaD2Floor = 1e-4, kViaD2Add = 0.001;
// swing height curve (docs/controller.md#swing-ankle-target)
constexpr double kAnkleBaseHeight = 0.04, kSwingMidAboveBase = 0.11, kSwingEndHeight = 0.05;
// panic level and height (docs/controller.md#behaviour-plan)
constexpr double kPanicSagittalInner = 0.3, kPanicSagittalOuter = 0.4;
constexpr double kPanicCoronalInner = 0.2, kPanicCoronalOuter = 0.3;
constexpr double kPanicHeight = 0.05;
// docs/controller.md#behaviour-plan: upper-body pose multipliers (sagittal, coronal, twist) for root, pelvis_lowerback, lowerback_torso,
// torso_head (CompiledStyle::pose_traj), written into components 2 (x), 1 (z) and 0 (y)
constexpr double kPoseMultipliers[4][3] = {{1.0, 1.0, 0.0}, {1.5, 1.5, 1.5}, {2.5, 2.5, 1.0}, {3.0, 1.0, 3.0}};
// docs/controller.md#turning
constexpr double kTurnRate = 2.0;  // rad/s, times the behaviour dt
constexpr double kTwistRateFactor = 4.0, kTwistClamp = 0.5, kHeadTwistFactor = 3.0;
constexpr double kImmediateTurn = 1.0, kTurnDone = 0.2, kHeadingDeadband = 0.01;
constexpr double kTurnSpeedMin = -0.5, kTurnSpeedMax = 0.6;
constexpr double kBigTurn = 2.5, kBigTurnSpeedMin = -0.2, kBigTurnSpeedMax = 0.3;
constexpr double kBadSide = 1.5, kBadSideTurn = 1.4, kBadSideVelocityFactor = 2.0;
constexpr double kTooFastFactor = 1.5, kTooFastMinSpeed = 0.5, kDurationShrink = 0.99;
constexpr double kTurnLeanSagittal = 0.01, kTurnLeanCoronalDivisor = 10.0;
constexpr double kFootAnglePhaseOffset = 0.2, kVelocityBlendOffset = 0.3;
// the unplanned-for height (docs/controller.md#terrain): 1.5 x the terrain height 0.1 s ahead of the swing foot
constexpr double kUnplannedGain = 1.5, kUnplannedLookAhead = 0.1;
// the slope adaptations: the ground's slope along the heading at the COM, at most 0.5 rad (kGravity: the
// original world's gravity)
constexpr double kMaxSlope = 0.5;
// swing heights from the ground: the ground the swing foot passes over, sampled from the foot to the toe margin
// beyond the predicted foothold
constexpr int kClearanceSamples = 8;

Quat yaw_quat(double a) { return axis_angle(a, Vec3::UnitY()); }

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

// shortest distance between segments p1-q1 and p2-q2
double segment_distance(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
  constexpr double eps = 1e-12;
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= eps && e <= eps) return r.norm();
  if (a <= eps) {
    t = clampd(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      s = clampd(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom != 0.0 ? clampd((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = clampd(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = clampd((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).norm();
}

Vec3 flat(const Vec3& v) { return Vec3(v.x(), 0.0, v.z()); }

}  // namespace

// the upper-body pose as offsets of the pose trajectories' components, mirrored with the stance
void BehaviourController::set_pose_offsets(const WalkControllerState& s, PoseController& pose, double lean_sagittal,
                                           double lean_coronal, double twist) const {
  const double sigma = s.stance == 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) {
    if (style_->pose_traj[i] < 0) continue;
    const CompiledStyle::Trajectory& tr = style_->trajectories[size_t(style_->pose_traj[i])];
    const double values[3] = {kPoseMultipliers[i][2] * twist * sigma, kPoseMultipliers[i][1] * lean_coronal * sigma,
                              kPoseMultipliers[i][0] * lean_sagittal};
    for (int c = 0; c < 3 && c < tr.n; ++c) pose.set_offset(tr.first + c, values[c]);
  }
}

// panic level (docs/controller.md#behaviour-plan)
double BehaviourController::panic_level(const WalkControllerState& s) const {
  if (s.turning) return 0.0;
  const double vs = s.desired_sagittal_speed, vc = s.desired_coronal_speed;
  return 0.5 * (fuzzy_range(s.v.z(), vs - kPanicSagittalOuter, vs - kPanicSagittalInner, vs + kPanicSagittalInner,
                            vs + kPanicSagittalOuter) +
                fuzzy_range(s.v.x(), vc - kPanicCoronalOuter, vc - kPanicCoronalInner, vc + kPanicCoronalInner,
                            vc + kPanicCoronalOuter));
}

// coronal step width; side effect: the coronal COM offset the virtual force tracks
// (docs/controller.md#speed-and-width-adjustments)
double BehaviourController::coronal_step(WalkControllerState& s, double step_x) const {
  const double width = s.requests.step_width;
  if (width < kMinStepWidth) return step_x;
  const bool left = s.stance == 0;
  const double w = left ? -width / 2 : width / 2;
  const double dx = s.d.x(), vx = s.v.x();
  double p = left ? fuzzy_range(dx, 1.15 * w, 0.5 * w, 0.25 * w, -0.25 * w) + fuzzy_range(vx, 2 * w, w, -w, -1.5 * w)
                  : fuzzy_range(dx, -0.25 * w, 0.25 * w, 0.5 * w, 1.15 * w) + fuzzy_range(vx, -1.5 * w, -w, w, 2 * w);
  p = clampd(p, 0.0, 1.0);
  const double offset = w * linear_interp(kWidthOffsetCurve, 2, std::abs(w));
  s.coronal_com_offset = (1 - p) * w;
  return p * (step_x + offset) + (1 - p) * w;
}

// does the straight swing path cross the stance foot's outward ray? (docs/controller.md#leg-crossing-avoidance)
bool BehaviourController::leg_crossing(const WalkControllerState& s, const BodyState* bodies, const Vec3& step) const {
  const int st = s.stance;
  const BodyState& stance_foot = bodies[style_->foot[st]];
  const Vec3 final_pos = rotate(s.heading_frame, step) + s.com;
  const Vec3 out = rotate(stance_foot.orientation, Vec3(st == 0 ? 1.0 : -1.0, 0.0, 0.0));
  return segment_distance(flat(bodies[style_->foot[1 - st]].position), flat(final_pos), flat(stance_foot.position),
                          flat(stance_foot.position + kSafetyRayLength * out)) < kCrossingDistance;
}

// where the swing foot should be at `phase` (character frame, relative to `com`):
// docs/controller.md#swing-foot-placement
Vec3 BehaviourController::swing_estimate(WalkControllerState& s, const BodyState* bodies, const Vec3& com, double phase,
                                         SwingEstimateTrace* tr, Vec3* step_out) const {
  const int st = s.stance;
  const Vec3& v = s.v;
  const double h = std::abs(s.com.y() - bodies[style_->foot[st]].position.y());
  const Vec3 raw = ip_step(v, h);
  Vec3 speed_adjusted = raw;
  speed_adjusted.z() -= s.desired_sagittal_speed / kSpeedStepDivisor;
  Vec3 width_adjusted = speed_adjusted;
  width_adjusted.x() = coronal_step(s, width_adjusted.x());
  Vec3 step = width_adjusted;
  const double lim = kStepClampFraction * kLegLength;
  step.x() = clampd(step.x(), -lim, lim);
  step.z() = clampd(step.z(), -lim, lim);
  if (step_out) *step_out = step;

  const Vec3 initial = rotate_inv(s.heading_frame, s.swing_start - com);
  const double t = clampd((1 - phase) * (1 - phase), 0.0, 1.0);
  const double panic = panic_level(s);
  const bool test = phase < kCrossingMaxPhase && panic < kCrossingMaxPanic;
  const bool crossing = test && leg_crossing(s, bodies, step);
  Vec3 result, via = Vec3::Zero();
  if (crossing) {
    // via point 5 cm medial of the stance foot; its phase from the distances to both ends (C: docs/controller.md, Q7)
    const BodyState& stance_foot = bodies[style_->foot[st]];
    const Vec3 out = unit_or_zero(flat(rotate(stance_foot.orientation, Vec3(st == 0 ? 1.0 : -1.0, 0.0, 0.0))));
    via = rotate_inv(s.heading_frame, stance_foot.position - kViaMedialOffset * out - s.com);
    via.y() = 0.0;
    Vec3 current = rotate_inv(s.heading_frame, initial);
    current.y() = 0.0;
    const double d1 = (step - via).norm();
    double d2 = (via - current).norm();
    if (d2 < kViaD2Floor) d2 = d1 + kViaD2Add;
    const double c = d1 / d2;
    const double via_phase = (1 + phase * c) / (1 + c);
    const double ts[3] = {0.0, via_phase, 1.0};
    const Vec3 vs[3] = {initial, via, step};
    result = catmull_rom3(ts, vs, 3, 1 - t);
  } else {
    result = step * (1 - t) + initial * t;
  }
  result.y() = 0.0;
  if (tr)
    *tr = SwingEstimateTrace{com,  phase, h,     raw,  speed_adjusted, width_adjusted, step,
                             initial, t, panic, test, crossing,       via,            result};
  return result;
}

// the per-step plan, from the state the previous post-step refreshed (docs/controller.md#behaviour-plan)
void BehaviourController::step(WalkControllerState& s, PoseController& pose, const BodyState* bodies) {
  const int st = s.stance, sw = 1 - st;
  const double phase = s.phase;
  const Vec3 swing_start_before = s.swing_start;
  const bool refresh_start = phase <= kSwingStartRefreshPhase;
  if (refresh_start) s.swing_start = pose.joint_position_from_child(bodies, style_->ankle[sw]);

  Vec3 step = Vec3::Zero();
  const Vec3 now = swing_estimate(s, bodies, s.com, phase, trace_ ? &trace_->estimate[0] : nullptr, &step);
  const Vec3 ahead = swing_estimate(s, bodies, s.com + kLookAhead * s.com_velocity, phase + kLookAhead,
                                    trace_ ? &trace_->estimate[1] : nullptr);
  s.swing_sagittal = {Knot{phase, now.z()}, Knot{phase + kLookAhead, ahead.z()}};
  s.swing_coronal = {Knot{phase, now.x()}, Knot{phase + kLookAhead, ahead.x()}};

  // on terrain only: the unplanned-for height and the adaptations (on flat ground none of it runs)
  if (terrain_) terrain_plan(s, pose, bodies, s.com + rotate(s.heading_frame, step));

  const WalkRequests& rq = s.requests;
  set_pose_offsets(s, pose, terrain_lean_ != 0.0 ? rq.lean_sagittal + terrain_lean_ : rq.lean_sagittal,
                   rq.lean_coronal, rq.twist);
  if (style_->stance_knee_traj >= 0 && style_->trajectories[style_->stance_knee_traj].n > 0)
    pose.set_offset(style_->trajectories[style_->stance_knee_traj].first, rq.knee_bend);
  s.leg_plane_angle = st == 0 ? -rq.duck_foot : rq.duck_foot;
  s.desired_heading = s.settled_heading;
  s.desired_sagittal_speed = rq.speed;
  s.desired_coronal_speed = rq.sideways_speed;
  // panic height, docs/controller.md#behaviour-plan
  pose.set_panic_height(kPanicHeight * (4 * phase - 4 * phase * phase) * panic_level(s));
  if (s.turning) turn_step(s, pose);

  if (trace_) trace_plan(s, pose, swing_start_before, refresh_start);
}

// the unplanned-for height of the original (docs/controller.md#terrain): 1.5 x the height its world oracle gives
// at the swing foot's centre of mass 0.1 s ahead (its position plus 0.1 s of its velocity); with the
// swing_from_ground adaptation, the ground under the swing start and the predicted foothold instead; the
// slope adaptations' lean and force
void BehaviourController::terrain_plan(const WalkControllerState& s, PoseController& pose, const BodyState* bodies,
                                       const Vec3& foothold) {
  const BodyState& foot = bodies[style_->foot[1 - s.stance]];
  unplanned_probe_ = foot.position + kUnplannedLookAhead * foot.velocity;
  const double ahead = terrain_->height_at(unplanned_probe_.x(), unplanned_probe_.z());
  double h = kUnplannedGain * ahead;
  if (adaptation_.swing_from_ground) {
    const double phase = clampd(s.phase, 0.0, 1.0);
    const double start = terrain_->height_at(s.swing_start.x(), s.swing_start.z());
    const double land = terrain_->height_at(foothold.x(), foothold.z());
    const Vec3 from = foot.position, to = foothold + adaptation_.toe_margin * rotate(s.heading_frame, Vec3::UnitZ());
    double clear = ahead;
    for (int k = 0; k <= kClearanceSamples; ++k) {
      const Vec3 p = from + (double(k) / kClearanceSamples) * (to - from);
      clear = std::max(clear, terrain_->height_at(p.x(), p.z()));
    }
    h = std::max((1 - phase) * start + phase * land, clear);
  }
  pose.set_unplanned_height(h);
  terrain_lean_ = 0.0;
  double force = 0.0;
  if (adaptation_.lean_per_slope != 0.0 || adaptation_.slope_force != 0.0) {
    const double base = adaptation_.slope_base;
    const Vec3 fwd = rotate(s.heading_frame, Vec3::UnitZ());
    const Vec3 a = s.com + base * fwd, b = s.com - base * fwd;
    const double here = terrain_->height_at(s.com.x(), s.com.z());
    const double ahead_slope = std::atan2(terrain_->height_at(a.x(), a.z()) - here, base);
    const double behind_slope = std::atan2(here - terrain_->height_at(b.x(), b.z()), base);
    // the gentler of the two, 0 where they disagree: a tread and the edge beyond it are no slope
    const double gentle = ahead_slope * behind_slope <= 0.0 ? 0.0
                          : std::abs(ahead_slope) < std::abs(behind_slope) ? ahead_slope : behind_slope;
    const double slope = clampd(gentle, -kMaxSlope, kMaxSlope);
    terrain_lean_ = adaptation_.lean_per_slope * slope;
    force = adaptation_.slope_force * style_->total_mass * kGravity * std::sin(slope);
  }
  pose.set_slope_force(force);
}

// at every stance change (and once at start-up), docs/controller.md#transition-plan
void BehaviourController::transition_plan(WalkControllerState& s, const BodyState* bodies) const {
  const int sw = 1 - s.stance;
  s.state_duration = s.requests.cycle_duration;
  s.swing_start = bodies[style_->foot[sw]].position;
  const double mid = kAnkleBaseHeight + kSwingMidAboveBase + s.requests.step_height;
  s.swing_height = {Knot{0.0, kAnkleBaseHeight}, Knot{0.5, mid}, Knot{1.0, kSwingEndHeight}};
  s.swing_sagittal = {Knot{0.0, 0.0}, Knot{1.0, 0.0}};
  s.swing_coronal = {Knot{0.0, 0.0}, Knot{1.0, 0.0}};
  if (s.heading_pending) start_turn(s, s.pending_heading);
}

// a heading request (docs/controller.md#turning)
void BehaviourController::request_heading(WalkControllerState& s, double psi) const {
  s.turning = false;
  s.heading_pending = true;
  s.pending_heading = psi;
  s.turn_nominal_duration = s.requests.cycle_duration;
  const double delta = heading_angle(yaw_quat(psi) * s.heading_frame.conjugate());
  if (std::abs(delta) < kImmediateTurn) start_turn(s, psi);
}

void BehaviourController::start_turn(WalkControllerState& s, double psi) const {
  const Quat& h = s.heading_frame;
  if (!s.turning) {
    s.body_twist = 0.0;
    s.turn_running = heading_angle(h);
  }
  s.heading_pending = false;
  s.turning = true;
  s.turn_angle = heading_angle(yaw_quat(psi) * h.conjugate());
  const double final_heading = wrap_angle(psi);
  s.turn_final = final_heading;
  s.turn_initial = heading_angle(h);
  s.turn_v0 = s.com_velocity;
  double vf = clampd(s.requests.speed, kTurnSpeedMin, kTurnSpeedMax);
  if (std::abs(s.turn_angle) > kBigTurn) vf = clampd(vf, kBigTurnSpeedMin, kBigTurnSpeedMax);
  s.turn_vf = rotate(yaw_quat(final_heading), Vec3(0.0, 0.0, vf));
  const bool left = s.stance == 0;
  if (((left && s.turn_angle < -kBadSide) || (!left && s.turn_angle > kBadSide)) && vf >= 0) {
    // turning across the stance leg: go part of the way now, the rest at the next stance change
    start_turn(s, s.turn_initial + (left ? -kBadSideTurn : kBadSideTurn));
    s.turn_vf *= kBadSideVelocityFactor;
    s.heading_pending = true;
    s.pending_heading = final_heading;
  }
}

void BehaviourController::turn_step(WalkControllerState& s, PoseController& pose) const {
  const Quat& h = s.heading_frame;
  const WalkRequests& rq = s.requests;
  const double speed = s.v.norm();
  // moving much faster than at the start and than the target velocity: shorten the steps
  if (speed > kTooFastFactor * s.turn_v0.norm() && speed > kTooFastFactor * s.turn_vf.norm() &&
      speed > kTooFastMinSpeed)
    s.state_duration *= kDurationShrink;
  else
    s.state_duration = s.turn_nominal_duration;
  const double rate = kTurnRate * kBehaviourDt;
  const Quat final_q = yaw_quat(s.turn_final);
  const double e_cur = heading_angle(h * final_q.conjugate());
  const Quat twist_q = yaw_quat(kHeadTwistFactor * s.body_twist);
  const double e_twist = heading_angle(h * final_q.conjugate() * twist_q.conjugate());
  const double e_des = heading_angle(final_q * yaw_quat(s.turn_running).conjugate());
  if (std::abs(e_des) > kHeadingDeadband) s.turn_running += clampd(e_des, -rate, rate);
  s.body_twist += clampd(e_twist, -kTwistRateFactor * rate, kTwistRateFactor * rate);
  s.body_twist = clampd(s.body_twist, -kTwistClamp, kTwistClamp);

  const double duck0 = s.stance == 0 ? -rq.duck_foot : rq.duck_foot;
  const double t = clampd(s.phase - kFootAnglePhaseOffset, 0.0, 1.0);
  const double kappa = clampd(2 * (s.turn_vf.norm() + 0.5), 0.0, 2.5);
  s.leg_plane_angle = (1 - t) * duck0 + t * (-s.body_twist * kappa);
  set_pose_offsets(s, pose, rq.lean_sagittal + kTurnLeanSagittal,
                   rq.lean_coronal - s.body_twist / kTurnLeanCoronalDivisor, s.body_twist);

  if (std::abs(e_cur) < kTurnDone) {
    s.body_twist = 0.0;
    s.turn_running = s.turn_final;
    s.settled_heading = s.turn_final;
    set_pose_offsets(s, pose, rq.lean_sagittal, rq.lean_coronal, rq.twist);
    s.leg_plane_angle = rq.duck_foot;  // docs/controller.md, Q12: not mirrored for the stance
    s.desired_sagittal_speed = rq.speed;
    s.desired_coronal_speed = rq.sideways_speed;
    s.state_duration = s.turn_nominal_duration;
    s.turning = false;
  } else {
    const double blend = s.turn_angle != 0.0
                             ? clampd(std::abs(e_cur / s.turn_angle) - kVelocityBlendOffset, 0.0, 1.0)
                             : 1.0;
    const Vec3 vel = rotate_inv(h, blend * s.turn_v0 + (1 - blend) * s.turn_vf);
    s.desired_sagittal_speed = vel.z();
    s.desired_coronal_speed = vel.x();
  }
  s.desired_heading = s.turn_running;
}

}  // namespace locotest
