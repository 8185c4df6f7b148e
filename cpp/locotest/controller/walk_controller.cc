#include "locotest/controller/walk_controller.h"

#include <algorithm>
#include <cstring>
#include <cmath>
#include <stdexcept>

#include "locotest/controller/control_math.h"

namespace locotest {
namespace {

// built-in constants of the original core and behaviour layer (docs/controller.md#one-step-in-order)
constexpr double kBehaviourDt = 0.0005;  // docs/controller.md, Q13: the behaviour layer is always told this dt
constexpr double kLookAhead = 0.001;     // docs/controller.md, Q13: look-ahead of the IK and swing estimate
// docs/controller.md#finite-state-machine-and-phase
constexpr double kMinTransitionPhase = 0.5;
constexpr double kMinSwingFootForce = 20.0;
constexpr double kWeightRatioEps = 1e-10;
// inverted-pendulum step and its adjustments (docs/controller.md#speed-and-width-adjustments)
constexpr double kSpeedStepDivisor = 20.0;
constexpr double kLegLength = 1.0, kStepClampFraction = 0.4;
constexpr double kMinStepWidth = 0.01;
constexpr Knot kWidthOffsetCurve[2] = {{0.05, 0.0}, {0.075, 0.5}};
// blending from the start position and leg-crossing avoidance (docs/controller.md#leg-crossing-avoidance)
constexpr double kSwingStartRefreshPhase = 0.01;
constexpr double kCrossingMaxPhase = 0.8, kCrossingMaxPanic = 0.5, kCrossingDistance = 0.02;
constexpr double kViaMedialOffset = 0.05, kSafetyRayLength = 100.0, kViaD2Floor = 1e-4, kViaD2Add = 0.001;
// swing height curve and IK (docs/controller.md#swing-ankle-target, docs/controller.md#swing-leg-ik)
constexpr double kAnkleBaseHeight = 0.04, kSwingMidAboveBase = 0.11, kSwingEndHeight = 0.05;
constexpr double kIkOmegaClamp = 5.0;
// virtual force and the stance-ankle filter (docs/controller.md#virtual-force, docs/controller.md#stance-ankle-filter)
constexpr double kVfSagittalVelocityGain = 30.0, kVfCoronalPositionGain = 20.0, kVfCoronalVelocityGain = 9.0;
constexpr double kVfClampX = 100.0, kVfClampZ = 60.0;
constexpr double kVfPelvisLowerbackFactor = 0.5, kVfLowerbackTorsoFactor = 0.3;
constexpr double kAnklePhaseMin = 0.2, kAnklePhaseMax = 0.8, kAnkleOpposingOmega = 0.2, kAnkleMaxOmega = 1.0;
constexpr double kAnkleZClamp = 20.0;
// docs/controller.md#rate-limit
constexpr double kRateLimit = 2000.0;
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

const Vec3 kKneeAxisInThigh(-1.0, 0.0, 0.0);
const Vec3 kDefaultLegPlaneNormal(-1.0, 0.0, 0.0);

Quat yaw_quat(double a) { return axis_angle(a, Vec3::UnitY()); }

double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

Vec3 clamp_each(const Vec3& v, double lim) {
  return Vec3(clampd(v.x(), -lim, lim), clampd(v.y(), -lim, lim), clampd(v.z(), -lim, lim));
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

void check_finite(double v, const char* what) {
  if (!std::isfinite(v))
    throw std::invalid_argument(std::string(what) + ": expected a finite number, got " + std::to_string(v));
}

}  // namespace

WalkController::WalkController(const CharacterModel& model, const ControllerSpec& spec)
    : WalkController(CompiledStyle::compile(model, spec)) {}

WalkController::WalkController(std::shared_ptr<const CompiledStyle> style) : style_(std::move(style)) {
  if (!style_) throw std::invalid_argument("WalkController: expected a compiled style, got null");
  const int nj = style_->n_joints;
  offsets_.assign(style_->components.size(), 0.0);
  component_memo_.assign(style_->components.size(), ComponentMemo());
  trajectory_memo_.assign(style_->trajectories.size(), TrajectoryMemo());
  joints_ = JointBatch(style_->gains, style_->anchor_parent);
  q_target_.assign(nj, Quat::Identity());
  omega_d_.assign(nj, Vec3::Zero());
  character_frame_.assign(nj, 0);
  tau_.assign(nj, Vec3::Zero());
  gravity_.assign(nj, Vec3::Zero());
  s_ = initial_state();
}

WalkControllerState WalkController::initial_state() const {
  WalkControllerState s;
  s.strength.assign(style_->n_joints, 1.0);
  s.applied.assign(style_->n_joints, Vec3::Zero());
  s.state_duration = style_->file_state_duration;
  s.requests.speed = style_->defaults.speed;
  s.requests.sideways_speed = style_->defaults.sideways_speed;
  s.requests.cycle_duration = style_->defaults.cycle_duration;
  s.requests.step_width = style_->defaults.step_width;
  s.requests.heading = style_->defaults.heading;
  s.requests.step_height = style_->defaults.step_height;
  return s;
}

// ---------------------------------------------------------------------------------------------
// start-up and setters

void WalkController::reset(const BodyState* bodies) {
  s_ = initial_state();
  std::fill(offsets_.begin(), offsets_.end(), 0.0);

  refresh(bodies);
  refreshed_ = true;
  request_heading(s_.requests.heading);
  transition_plan(bodies);
}

void WalkController::set_speed(double v) {
  check_finite(v, "speed");
  s_.requests.speed = v;
}
void WalkController::set_sideways_speed(double v) {
  check_finite(v, "sideways_speed");
  s_.requests.sideways_speed = v;
}
void WalkController::set_heading(double psi) {
  check_finite(psi, "heading");
  s_.requests.heading = psi;
  request_heading(psi);
}
void WalkController::set_step_width(double w) {
  check_finite(w, "step_width");
  if (w < 0) throw std::invalid_argument("step_width: expected a width >= 0 m, got " + std::to_string(w));
  s_.requests.step_width = w;
}
void WalkController::set_cycle_duration(double t) {
  check_finite(t, "cycle_duration");
  if (!(t > 0)) throw std::invalid_argument("cycle_duration: expected a duration > 0 s, got " + std::to_string(t));
  s_.requests.cycle_duration = t;
}
void WalkController::set_step_height(double h) {
  check_finite(h, "step_height");
  s_.requests.step_height = h;
}
void WalkController::set_upper_body_pose(double lean_sagittal, double lean_coronal, double twist) {
  check_finite(lean_sagittal, "lean_sagittal");
  check_finite(lean_coronal, "lean_coronal");
  check_finite(twist, "twist");
  s_.requests.lean_sagittal = lean_sagittal;
  s_.requests.lean_coronal = lean_coronal;
  s_.requests.twist = twist;
}
void WalkController::set_knee_bend(double angle) {
  check_finite(angle, "knee_bend");
  s_.requests.knee_bend = angle;
}
void WalkController::set_duck_foot(double angle) {
  check_finite(angle, "duck_foot");
  s_.requests.duck_foot = angle;
}

Vec3 WalkController::leg_plane_normal(double angle) { return rotate(yaw_quat(angle), kDefaultLegPlaneNormal); }

double WalkController::heading_now() const { return heading_angle(s_.heading_frame); }

void WalkController::set_state(const WalkControllerState& s) {
  if (int(s.strength.size()) != style_->n_joints || int(s.applied.size()) != style_->n_joints)
    throw std::invalid_argument("WalkController::set_state: expected " + std::to_string(style_->n_joints) +
                                " joints in strength and applied, got " + std::to_string(s.strength.size()) + " and " +
                                std::to_string(s.applied.size()));
  if (s.stance != 0 && s.stance != 1)
    throw std::invalid_argument("WalkController::set_state: stance must be 0 or 1, got " + std::to_string(s.stance));
  if (!(s.state_duration > 0))
    throw std::invalid_argument("WalkController::set_state: state_duration must be > 0");
  s_ = s;
  refreshed_ = false;  // its H, COM, d and v are not those of any bodies seen here
}

void WalkController::set_trace(WalkControllerTrace* trace) {
  trace_ = trace;
  if (trace_) trace_->resize(style_->n_joints);
}

// ---------------------------------------------------------------------------------------------
// state the controller reads

// character frame, whole-body COM, d and v (docs/controller.md#the-character-frame-d-and-v)
void WalkController::refresh(const BodyState* bodies) {
  s_.heading_frame = heading_of(bodies[style_->root].orientation);
  Vec3 com = Vec3::Zero(), vel = Vec3::Zero();
  for (int b = 0; b < style_->n_bodies; ++b) {
    com += bodies[b].position * style_->mass[b];
    vel += bodies[b].velocity * style_->mass[b];
  }
  s_.com = com / style_->total_mass;
  s_.com_velocity = vel / style_->total_mass;
  s_.d = rotate_inv(s_.heading_frame, s_.com - bodies[style_->foot[s_.stance]].position);
  s_.v = rotate_inv(s_.heading_frame, s_.com_velocity);
}

// per-foot forces (toes included), heel/toe flags in the foot frame, stance weight ratio (docs/controller.md#contacts)
void WalkController::read_contacts(const BodyState* bodies, const Contact* contacts, int n) {
  foot_force_[0] = foot_force_[1] = Vec3::Zero();
  heel_[0] = heel_[1] = toe_[0] = toe_[1] = false;
  for (int i = 0; i < n; ++i) {
    const Contact& c = contacts[i];
    if (c.body < 0 || c.body >= style_->n_bodies) continue;
    const int side = style_->foot_side[c.body];
    if (side < 0) continue;
    foot_force_[side] += c.force;
    const BodyState& foot = bodies[style_->foot[side]];
    const double z = rotate_inv(foot.orientation, c.point - foot.position).z();
    if (z < 0) heel_[side] = true;
    if (z > 0) toe_[side] = true;
  }
  has_contacts_ = n > 0;
  const int st = s_.stance;
  const double fs = foot_force_[st].y(), fw = foot_force_[1 - st].y();
  weight_ratio_ = std::abs(fs + fw) < kWeightRatioEps ? -1.0 : fs / (fs + fw);
  if (trace_) trace_contacts(n);
}

// ---------------------------------------------------------------------------------------------
// behaviour layer (docs/controller.md#behaviour-plan)

void WalkController::set_pose_offsets(double lean_sagittal, double lean_coronal, double twist) {
  const double sigma = s_.stance == 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) {
    if (style_->pose_traj[i] < 0) continue;
    const CompiledStyle::Trajectory& tr = style_->trajectories[size_t(style_->pose_traj[i])];
    const double values[3] = {kPoseMultipliers[i][2] * twist * sigma, kPoseMultipliers[i][1] * lean_coronal * sigma,
                              kPoseMultipliers[i][0] * lean_sagittal};
    for (int c = 0; c < 3 && c < tr.n; ++c) offsets_[size_t(tr.first + c)] = values[c];
  }
}

// panic level (docs/controller.md#behaviour-plan)
double WalkController::panic_level() const {
  if (s_.turning) return 0.0;
  const double vs = s_.desired_sagittal_speed, vc = s_.desired_coronal_speed;
  return 0.5 * (fuzzy_range(s_.v.z(), vs - kPanicSagittalOuter, vs - kPanicSagittalInner, vs + kPanicSagittalInner,
                            vs + kPanicSagittalOuter) +
                fuzzy_range(s_.v.x(), vc - kPanicCoronalOuter, vc - kPanicCoronalInner, vc + kPanicCoronalInner,
                            vc + kPanicCoronalOuter));
}

// coronal step width; side effect: the coronal COM offset the virtual force tracks
// (docs/controller.md#speed-and-width-adjustments)
double WalkController::coronal_step(double step_x) {
  const double width = s_.requests.step_width;
  if (width < kMinStepWidth) return step_x;
  const bool left = s_.stance == 0;
  const double w = left ? -width / 2 : width / 2;
  const double dx = s_.d.x(), vx = s_.v.x();
  double p = left ? fuzzy_range(dx, 1.15 * w, 0.5 * w, 0.25 * w, -0.25 * w) + fuzzy_range(vx, 2 * w, w, -w, -1.5 * w)
                  : fuzzy_range(dx, -0.25 * w, 0.25 * w, 0.5 * w, 1.15 * w) + fuzzy_range(vx, -1.5 * w, -w, w, 2 * w);
  p = clampd(p, 0.0, 1.0);
  const double offset = w * linear_interp(kWidthOffsetCurve, 2, std::abs(w));
  s_.coronal_com_offset = (1 - p) * w;
  return p * (step_x + offset) + (1 - p) * w;
}

// does the straight swing path cross the stance foot's outward ray? (docs/controller.md#leg-crossing-avoidance)
bool WalkController::leg_crossing(const BodyState* bodies, const Vec3& step) const {
  const int st = s_.stance;
  const BodyState& stance_foot = bodies[style_->foot[st]];
  const Vec3 final_pos = rotate(s_.heading_frame, step) + s_.com;
  const Vec3 out = rotate(stance_foot.orientation, Vec3(st == 0 ? 1.0 : -1.0, 0.0, 0.0));
  return segment_distance(flat(bodies[style_->foot[1 - st]].position), flat(final_pos), flat(stance_foot.position),
                          flat(stance_foot.position + kSafetyRayLength * out)) < kCrossingDistance;
}

// where the swing foot should be at `phase` (character frame, relative to `com`):
// docs/controller.md#swing-foot-placement
Vec3 WalkController::swing_estimate(const BodyState* bodies, const Vec3& com, double phase, SwingEstimateTrace* tr) {
  const int st = s_.stance;
  const Vec3& v = s_.v;
  const double h = std::abs(s_.com.y() - bodies[style_->foot[st]].position.y());
  const Vec3 raw = ip_step(v, h);
  Vec3 speed_adjusted = raw;
  speed_adjusted.z() -= s_.desired_sagittal_speed / kSpeedStepDivisor;
  Vec3 width_adjusted = speed_adjusted;
  width_adjusted.x() = coronal_step(width_adjusted.x());
  Vec3 step = width_adjusted;
  const double lim = kStepClampFraction * kLegLength;
  step.x() = clampd(step.x(), -lim, lim);
  step.z() = clampd(step.z(), -lim, lim);

  const Vec3 initial = rotate_inv(s_.heading_frame, s_.swing_start - com);
  const double t = clampd((1 - phase) * (1 - phase), 0.0, 1.0);
  const double panic = panic_level();
  const bool test = phase < kCrossingMaxPhase && panic < kCrossingMaxPanic;
  const bool crossing = test && leg_crossing(bodies, step);
  Vec3 result, via = Vec3::Zero();
  if (crossing) {
    // via point 5 cm medial of the stance foot; its phase from the distances to both ends (C: docs/controller.md, Q7)
    const BodyState& stance_foot = bodies[style_->foot[st]];
    const Vec3 out = unit_or_zero(flat(rotate(stance_foot.orientation, Vec3(st == 0 ? 1.0 : -1.0, 0.0, 0.0))));
    via = rotate_inv(s_.heading_frame, stance_foot.position - kViaMedialOffset * out - s_.com);
    via.y() = 0.0;
    Vec3 current = rotate_inv(s_.heading_frame, initial);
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
void WalkController::behaviour_step(const BodyState* bodies) {
  const int st = s_.stance, sw = 1 - st;
  const double phase = s_.phase;
  const Vec3 swing_start_before = s_.swing_start;
  const bool refresh_start = phase <= kSwingStartRefreshPhase;
  if (refresh_start) s_.swing_start = joint_position_from_child(bodies, style_->ankle[sw]);

  const Vec3 now = swing_estimate(bodies, s_.com, phase, trace_ ? &trace_->estimate[0] : nullptr);
  const Vec3 ahead = swing_estimate(bodies, s_.com + kLookAhead * s_.com_velocity, phase + kLookAhead,
                                    trace_ ? &trace_->estimate[1] : nullptr);
  s_.swing_sagittal = {Knot{phase, now.z()}, Knot{phase + kLookAhead, ahead.z()}};
  s_.swing_coronal = {Knot{phase, now.x()}, Knot{phase + kLookAhead, ahead.x()}};

  const WalkRequests& rq = s_.requests;
  set_pose_offsets(rq.lean_sagittal, rq.lean_coronal, rq.twist);
  if (style_->stance_knee_traj >= 0 && style_->trajectories[style_->stance_knee_traj].n > 0)
    offsets_[size_t(style_->trajectories[style_->stance_knee_traj].first)] = rq.knee_bend;
  s_.leg_plane_angle = st == 0 ? -rq.duck_foot : rq.duck_foot;
  s_.desired_heading = s_.settled_heading;
  s_.desired_sagittal_speed = rq.speed;
  s_.desired_coronal_speed = rq.sideways_speed;
  // panic height (flat ground: no unplanned-for height), docs/controller.md#behaviour-plan
  panic_height_ = kPanicHeight * (4 * phase - 4 * phase * phase) * panic_level();
  if (s_.turning) turn_step();

  if (trace_) trace_plan(swing_start_before, refresh_start);
}

// at every stance change (and once at start-up), docs/controller.md#transition-plan
void WalkController::transition_plan(const BodyState* bodies) {
  const int sw = 1 - s_.stance;
  s_.state_duration = s_.requests.cycle_duration;
  s_.swing_start = bodies[style_->foot[sw]].position;
  const double mid = kAnkleBaseHeight + kSwingMidAboveBase + s_.requests.step_height;
  s_.swing_height = {Knot{0.0, kAnkleBaseHeight}, Knot{0.5, mid}, Knot{1.0, kSwingEndHeight}};
  s_.swing_sagittal = {Knot{0.0, 0.0}, Knot{1.0, 0.0}};
  s_.swing_coronal = {Knot{0.0, 0.0}, Knot{1.0, 0.0}};
  if (s_.heading_pending) start_turn(s_.pending_heading);
}

// a heading request (docs/controller.md#turning)
void WalkController::request_heading(double psi) {
  s_.turning = false;
  s_.heading_pending = true;
  s_.pending_heading = psi;
  s_.turn_nominal_duration = s_.requests.cycle_duration;
  const double delta = heading_angle(yaw_quat(psi) * s_.heading_frame.conjugate());
  if (std::abs(delta) < kImmediateTurn) start_turn(psi);
}

void WalkController::start_turn(double psi) {
  const Quat& h = s_.heading_frame;
  if (!s_.turning) {
    s_.body_twist = 0.0;
    s_.turn_running = heading_angle(h);
  }
  s_.heading_pending = false;
  s_.turning = true;
  s_.turn_angle = heading_angle(yaw_quat(psi) * h.conjugate());
  const double final_heading = wrap_angle(psi);
  s_.turn_final = final_heading;
  s_.turn_initial = heading_angle(h);
  s_.turn_v0 = s_.com_velocity;
  double vf = clampd(s_.requests.speed, kTurnSpeedMin, kTurnSpeedMax);
  if (std::abs(s_.turn_angle) > kBigTurn) vf = clampd(vf, kBigTurnSpeedMin, kBigTurnSpeedMax);
  s_.turn_vf = rotate(yaw_quat(final_heading), Vec3(0.0, 0.0, vf));
  const bool left = s_.stance == 0;
  if (((left && s_.turn_angle < -kBadSide) || (!left && s_.turn_angle > kBadSide)) && vf >= 0) {
    // turning across the stance leg: go part of the way now, the rest at the next stance change
    start_turn(s_.turn_initial + (left ? -kBadSideTurn : kBadSideTurn));
    s_.turn_vf *= kBadSideVelocityFactor;
    s_.heading_pending = true;
    s_.pending_heading = final_heading;
  }
}

void WalkController::turn_step() {
  const Quat& h = s_.heading_frame;
  const WalkRequests& rq = s_.requests;
  const double speed = s_.v.norm();
  // moving much faster than at the start and than the target velocity: shorten the steps
  if (speed > kTooFastFactor * s_.turn_v0.norm() && speed > kTooFastFactor * s_.turn_vf.norm() &&
      speed > kTooFastMinSpeed)
    s_.state_duration *= kDurationShrink;
  else
    s_.state_duration = s_.turn_nominal_duration;
  const double rate = kTurnRate * kBehaviourDt;
  const Quat final_q = yaw_quat(s_.turn_final);
  const double e_cur = heading_angle(h * final_q.conjugate());
  const Quat twist_q = yaw_quat(kHeadTwistFactor * s_.body_twist);
  const double e_twist = heading_angle(h * final_q.conjugate() * twist_q.conjugate());
  const double e_des = heading_angle(final_q * yaw_quat(s_.turn_running).conjugate());
  if (std::abs(e_des) > kHeadingDeadband) s_.turn_running += clampd(e_des, -rate, rate);
  s_.body_twist += clampd(e_twist, -kTwistRateFactor * rate, kTwistRateFactor * rate);
  s_.body_twist = clampd(s_.body_twist, -kTwistClamp, kTwistClamp);

  const double duck0 = s_.stance == 0 ? -rq.duck_foot : rq.duck_foot;
  const double t = clampd(s_.phase - kFootAnglePhaseOffset, 0.0, 1.0);
  const double kappa = clampd(2 * (s_.turn_vf.norm() + 0.5), 0.0, 2.5);
  s_.leg_plane_angle = (1 - t) * duck0 + t * (-s_.body_twist * kappa);
  set_pose_offsets(rq.lean_sagittal + kTurnLeanSagittal, rq.lean_coronal - s_.body_twist / kTurnLeanCoronalDivisor,
                   s_.body_twist);

  if (std::abs(e_cur) < kTurnDone) {
    s_.body_twist = 0.0;
    s_.turn_running = s_.turn_final;
    s_.settled_heading = s_.turn_final;
    set_pose_offsets(rq.lean_sagittal, rq.lean_coronal, rq.twist);
    s_.leg_plane_angle = rq.duck_foot;  // docs/controller.md, Q12: not mirrored for the stance
    s_.desired_sagittal_speed = rq.speed;
    s_.desired_coronal_speed = rq.sideways_speed;
    s_.state_duration = s_.turn_nominal_duration;
    s_.turning = false;
  } else {
    const double blend = s_.turn_angle != 0.0
                             ? clampd(std::abs(e_cur / s_.turn_angle) - kVelocityBlendOffset, 0.0, 1.0)
                             : 1.0;
    const Vec3 vel = rotate_inv(h, blend * s_.turn_v0 + (1 - blend) * s_.turn_vf);
    s_.desired_sagittal_speed = vel.z();
    s_.desired_coronal_speed = vel.x();
  }
  s_.desired_heading = s_.turn_running;
}

// ---------------------------------------------------------------------------------------------
// low-level controller

// targets of every joint and of the root at the current phase (docs/controller.md#targets)
void WalkController::evaluate_targets() {
  const int st = s_.stance;
  const double phase = std::min(s_.phase, 1.0);
  const Vec3& d = s_.d;
  const Vec3& v = s_.v;
  for (int j = 0; j < style_->n_joints; ++j) {
    q_target_[j] = Quat::Identity();
    omega_d_[j] = Vec3::Zero();
    character_frame_[j] = 0;
  }
  root_target_ = Quat::Identity();
  root_strength_ = 1.0;
  bool swing_hip_has_trajectory = false;
  const int swing_hip = style_->hip[1 - st];
  const Knot* knots = style_->knots.data();
  const ReverseOn reversed_by = st == 0 ? ReverseOn::kLeft : ReverseOn::kRight;
  const int n_trajectories = int(style_->trajectories.size());
  for (int k = 0; k < n_trajectories; ++k) {
    const CompiledStyle::Trajectory& tr = style_->trajectories[size_t(k)];
    TrajectoryMemo& memo = trajectory_memo_[size_t(k)];
    // the target is a pure function of the components' angles: when none changed since the last step,
    // the last product is the answer, bit for bit
    bool same = memo.has_last_target;
    const CompiledStyle::Component* comps = style_->components.data() + tr.first;
    const CompiledStyle::ComponentRotation* rots = style_->rotations.data() + tr.first;
    ComponentMemo* last = component_memo_.data() + tr.first;
    const double* offsets = offsets_.data() + tr.first;
    const int n = tr.n;
    for (int i = 0; i < n; ++i) {
      const CompiledStyle::Component& comp = comps[i];
      double theta = offsets[i];
      if (comp.is_constant) {
        if (!comp.base.empty()) theta += comp.constant;  // the one knot's value, times a scale of 1
      } else {
        double scale = 1.0;
        if (!comp.d_scale.empty()) scale *= linear_interp(knots + comp.d_scale.first, comp.d_scale.n, d.z());
        if (!comp.v_scale.empty()) scale *= linear_interp(knots + comp.v_scale.first, comp.v_scale.n, v.z());
        if (!comp.base.empty()) theta += catmull_rom(knots + comp.base.first, comp.base.n, phase) * scale;
      }
      if (comp.reverse_on == reversed_by) theta = -theta;
      if (comp.has_feedback) {
        const LinearFeedback& f = rots[i].feedback;
        theta += f.cd * clampd(d.dot(f.projection_axis), f.d_min, f.d_max) +
                 f.cv * clampd(v.dot(f.projection_axis), f.v_min, f.v_max);
      }
      uint64_t bits;
      std::memcpy(&bits, &theta, sizeof bits);
      if (!last[i].has_last || bits != last[i].last_theta_bits) {
        last[i].has_last = true;
        last[i].last_theta_bits = bits;
        last[i].last_rotation = axis_angle(theta, rots[i].axis);
        same = false;
      }
    }
    if (!same) {
      Quat q = n > 0 ? last[0].last_rotation : Quat::Identity();
      for (int i = 1; i < n; ++i) q = last[i].last_rotation * q;
      memo.last_target = q;
      memo.has_last_target = true;
    }
    const Quat& q = memo.last_target;
    const double strength = tr.strength.empty() ? 1.0 : catmull_rom(knots + tr.strength.first, tr.strength.n, phase);
    const int j = tr.joint[st];
    if (j < 0) {
      root_target_ = q;
      root_strength_ = strength;
    } else {
      q_target_[j] = q;
      character_frame_[j] = tr.frame == TargetFrame::kCharacter;
      s_.strength[j] = strength;
      if (j == swing_hip) swing_hip_has_trajectory = true;
    }
  }
  if (trace_) trace_targets(phase, swing_hip_has_trajectory);
}

// swing-ankle target at phase t for a COM position (docs/controller.md#swing-ankle-target)
Vec3 WalkController::swing_target(double t, const Vec3& com) const {
  const double x = catmull_rom(s_.swing_coronal.data(), 2, t);
  const double z = catmull_rom(s_.swing_sagittal.data(), 2, t);
  Vec3 p = com + rotate(s_.heading_frame, Vec3(x, 0.0, z));
  p.y() = catmull_rom(s_.swing_height.data(), 3, t) + panic_height_;
  // docs/controller.md, Q6: the style deltas are world-axis offsets; the coronal one mirrors with the stance
  const double sigma = s_.stance == 0 ? 1.0 : -1.0;
  p += Vec3(sigma * catmull_rom(style_->delta_coronal, t), catmull_rom(style_->delta_height, t), catmull_rom(style_->delta_sagittal, t));
  return p;
}

void WalkController::swing_leg_ik(const BodyState* bodies) {
  const int sw = 1 - s_.stance;
  const int hip = style_->hip[sw], knee = style_->knee[sw], ankle = style_->ankle[sw];
  const double phase = std::min(s_.phase, 1.0);
  const Vec3 now = swing_target(phase, s_.com);
  const Vec3 future = swing_target(std::min(phase + kLookAhead, 1.0), s_.com + kLookAhead * s_.com_velocity);

  const BodyState& pelvis = bodies[style_->root];
  const Vec3& hip_anchor = style_->anchor_parent[hip];
  const Vec3 p = rotate_inv(pelvis.orientation, now - pelvis.position);
  const Vec3 u_hip = pelvis.velocity + pelvis.angular_velocity.cross(rotate(pelvis.orientation, hip_anchor));
  const Vec3 p_future = rotate_inv(pelvis.orientation, future - kLookAhead * u_hip - pelvis.position);
  const Vec3& normal = leg_plane_normal_.get(s_.leg_plane_angle, leg_plane_normal);
  const Vec3 thigh = style_->anchor_parent[knee] - style_->anchor_child[hip];
  const Vec3 shin = style_->anchor_parent[ankle] - style_->anchor_child[knee];

  const Vec3 targets[2] = {p, p_future};
  Quat q_hips[2], q_knees[2];
  two_link_ik2(hip_anchor, targets, normal, thigh, shin, kKneeAxisInThigh, q_hips, q_knees);
  const Quat &q_hip = q_hips[0], &q_knee = q_knees[0], &q_hip_next = q_hips[1], &q_knee_next = q_knees[1];
  const Vec3 omega_hip = clamp_each(2.0 * (q_hip_next * q_hip.conjugate()).vec() / kLookAhead -
                                        rotate_inv(pelvis.orientation, pelvis.angular_velocity),
                                    kIkOmegaClamp);
  const Vec3 omega_knee = clamp_each(2.0 * (q_knee_next * q_knee.conjugate()).vec() / kLookAhead, kIkOmegaClamp);

  q_target_[hip] = q_hip;
  q_target_[knee] = q_knee;
  omega_d_[hip] = omega_hip;
  omega_d_[knee] = omega_knee;
  character_frame_[hip] = character_frame_[knee] = 0;

  if (trace_) trace_swing_leg_ik(phase, now, future, p, p_future, u_hip, normal);
}

// what of the virtual-force torque the stance ankle may take (docs/controller.md#stance-ankle-filter)
Vec3 WalkController::ankle_filter(const BodyState* bodies, const Vec3& tau) const {
  const int st = s_.stance;
  const BodyState& foot = bodies[style_->foot[st]];
  Vec3 t = rotate_inv(foot.orientation, tau);
  const Vec3 w = rotate_inv(foot.orientation, foot.angular_velocity);
  if (!toe_[st] || s_.phase < kAnklePhaseMin || s_.phase > kAnklePhaseMax) t.x() = 0.0;
  if ((w.z() < -kAnkleOpposingOmega && t.z() > 0) || (w.z() > kAnkleOpposingOmega && t.z() < 0)) t.z() = 0.0;
  if (std::abs(w.z()) > kAnkleMaxOmega) t.z() = 0.0;
  if (std::abs(w.x()) > kAnkleMaxOmega) t.x() = 0.0;
  t.z() = clampd(t.z(), -kAnkleZClamp, kAnkleZClamp);
  return rotate(foot.orientation, t);
}

// desired COM force realised through the stance leg and lower back (Jacobian transpose),
// docs/controller.md#virtual-force
void WalkController::virtual_force(const BodyState* bodies) {
  const int st = s_.stance;
  const Vec3& d = s_.d;
  const Vec3& v = s_.v;
  const double ax = kVfCoronalPositionGain * (-d.x() + s_.coronal_com_offset) +
                    kVfCoronalVelocityGain * (s_.desired_coronal_speed - v.x());
  const double az = kVfSagittalVelocityGain * (s_.desired_sagittal_speed - v.z());
  Vec3 f_char(style_->total_mass * ax, 0.0, style_->total_mass * az);
  f_char.x() = clampd(f_char.x(), -kVfClampX, kVfClampX);
  f_char.z() = clampd(f_char.z(), -kVfClampZ, kVfClampZ);
  const Vec3 f = rotate(s_.heading_frame, f_char);

  const int shin = style_->shin[st], thigh = style_->thigh[st];
  const Vec3 a = joint_position_from_child(bodies, style_->ankle[st]);
  const Vec3 k = joint_position_from_child(bodies, style_->knee[st]);
  const Vec3 p = joint_position_from_child(bodies, style_->hip[st]);
  const Vec3 l = joint_position_from_child(bodies, style_->pelvis_lowerback);
  const Vec3 t = joint_position_from_child(bodies, style_->lowerback_torso);
  const double mb = style_->chain_mass[st];
  auto moment = [&](int b, const Vec3& origin) -> Vec3 { return style_->mass[b] * (bodies[b].position - origin); };
  const Vec3 f1 =
      (moment(shin, a) + moment(thigh, a) + moment(style_->root, a) + moment(style_->lower_back, a) + moment(style_->torso, a)) / mb;
  const Vec3 f2 = (moment(thigh, k) + moment(style_->root, k) + moment(style_->lower_back, k) + moment(style_->torso, k)) / mb;
  const Vec3 f3 = (moment(style_->root, p) + moment(style_->lower_back, p) + moment(style_->torso, p)) / mb;
  const Vec3 f4 = (moment(style_->lower_back, l) + moment(style_->torso, l)) / mb;
  const Vec3 f5 = moment(style_->torso, t) / mb;

  const Vec3 ankle_raw = f1.cross(f);
  const Vec3 ankle = ankle_filter(bodies, ankle_raw);
  const Vec3 knee = f2.cross(f);
  const Vec3 hip = f3.cross(f);
  const Vec3 back = -kVfPelvisLowerbackFactor * f4.cross(f);
  const Vec3 chest = -kVfLowerbackTorsoFactor * f5.cross(f);
  const Vec3 added[5] = {ankle, knee, hip, back, chest};
  const int joints[5] = {style_->ankle[st], style_->knee[st], style_->hip[st], style_->pelvis_lowerback,
                         style_->lowerback_torso};
  for (int i = 0; i < 5; ++i) tau_[joints[i]] += added[i];
  root_feedforward_ = -hip;

  if (trace_) trace_virtual_force(f, f_char, a, f1, ankle_raw, joints, added);
}

// root torque redistributed onto the hips, stance-hip damping, hip clamps (docs/controller.md#root-control)
void WalkController::root_control(const BodyState* bodies) {
  const int st = s_.stance;
  const int stance_hip = style_->hip[st], swing_hip = style_->hip[1 - st];
  const BodyState& pelvis = bodies[style_->root];
  const Quat target = desired_heading_q_.get(s_.desired_heading, yaw_quat) * root_target_;
  const Vec3 root_pd =
      rotate(pelvis.orientation, pd_torque_child(pelvis.orientation, target,
                                                 rotate_inv(pelvis.orientation, pelvis.angular_velocity),
                                                 Vec3::Zero(), style_->root_gains, 1.0));
  const Vec3 root = root_pd + root_feedforward_;
  double strength = clampd(root_strength_, 0.0, 1.0);
  if (weight_ratio_ < 0) strength = 0.0;
  Vec3 attached = Vec3::Zero();
  for (int j : style_->pelvis_joints) attached += tau_[j];
  const Vec3 makeup = -attached - root;
  const double r = weight_ratio_;
  tau_[stance_hip] += r * strength * makeup;
  tau_[swing_hip] += (1 - r) * strength * makeup;
  const Vec3 stance_before_damping = tau_[stance_hip];

  // docs/controller.md, Q9: the damping grows with the square of the relative velocity
  Vec3 w = pelvis.angular_velocity - bodies[style_->thigh[st]].angular_velocity;
  const double lambda = w.norm();
  if (lambda > style_->stance_hip_max_velocity) w *= style_->stance_hip_max_velocity / lambda;
  const Vec3 damping = -style_->stance_hip_damping * lambda * w;
  tau_[stance_hip] += damping;

  Vec3 in_thigh[2];
  const int hips[2] = {stance_hip, swing_hip};
  for (int i = 0; i < 2; ++i) {
    const int j = hips[i];
    const Quat& q = bodies[style_->child[j]].orientation;
    Vec3 tc = rotate_inv(q, tau_[j]);
    in_thigh[i] = tc;
    for (int a = 0; a < 3; ++a) {
      const double lim = style_->gains[j].scale[a] * style_->gains[j].torque_limit;
      tc[a] = clampd(tc[a], -lim, lim);
    }
    tau_[j] = rotate(q, tc);
  }

  if (trace_)
    trace_root_control(bodies, strength, target, root_pd, root, makeup, stance_before_damping, damping, in_thigh);
}

// PD torque of every joint, world frame (docs/controller.md#pd-law). The law runs in the child frame (it clamps there):
// q_p q_r = q_c, so the parent-frame velocities and torque need never be formed. The joints go through the law
// together (JointBatch): gather, one pass over all joints, scatter
void WalkController::pd_torques(const BodyState* bodies) {
  const int st = s_.stance;
  const int swing_hip = style_->hip[1 - st], swing_knee = style_->knee[1 - st];
  const Quat& h = s_.heading_frame;
  for (int j = 0; j < style_->n_joints; ++j) {
    const BodyState& p = bodies[style_->parent[j]];
    const BodyState& c = bodies[style_->child[j]];
    if (character_frame_[j])
      joints_.set_pd_inputs(j, p.orientation, c.orientation, p.orientation.conjugate() * h * q_target_[j],
                            c.angular_velocity, Vec3::Zero(), s_.strength[j]);
    else
      joints_.set_pd_inputs(j, p.orientation, c.orientation, q_target_[j], c.angular_velocity - p.angular_velocity,
                            Vec3::Zero(), s_.strength[j]);
  }
  // the swing hip and knee are the only joints with a desired velocity (parent frame, from the IK)
  for (int j : {swing_hip, swing_knee}) {
    if (character_frame_[j]) continue;
    const Quat q_r = bodies[style_->parent[j]].orientation.conjugate() * bodies[style_->child[j]].orientation;
    joints_.set_desired_velocity(j, rotate_inv(q_r, omega_d_[j]));
  }
  joints_.pd();
  for (int j = 0; j < style_->n_joints; ++j) tau_[j] = joints_.pd_torque(j);
  if (trace_) trace_pd(bodies);
}

// bubbling, except through the stance hip and stance knee (docs/controller.md#bubbling, docs/controller.md, Q8)
void WalkController::bubble_torques() {
  const int st = s_.stance;
  const int stance_hip = style_->hip[st], stance_knee = style_->knee[st];
  for (int j = style_->n_joints - 1; j >= 0; --j) {
    if (j == stance_hip || j == stance_knee || style_->joint_above[j] < 0) continue;
    tau_[style_->joint_above[j]] += tau_[j];
  }
  if (trace_) trace_torques(TorqueStage::kBubbled);
}

// gravity compensation of every body below a non-stance-leg joint (docs/controller.md#gravity-compensation;
// docs/controller.md, Q10: the stance toes count). A joint
// carries sum_b (p_b - joint) x m_b g over the bodies below it = (sum_b m_b p_b - M joint) x g: the sums
// gather from the leaves up (joints are ordered parents first), then one cross product per joint
void WalkController::gravity_compensation(const BodyState* bodies) {
  const int st = s_.stance;
  const double* weight = style_->below_weight[st].data();
  const double* mass = style_->below_mass[st].data();
  // the sums of m_b p_b, x and z only (the torque does not depend on y), straight into the batch, whose
  // parent orientations are there since pd_torques
  for (int j = 0; j < style_->n_joints; ++j) {
    const Vec3& p = bodies[style_->child[j]].position;
    const bool carried = weight[j] != 0.0;
    joints_.set_gravity_inputs(j, bodies[style_->parent[j]].position, carried ? weight[j] * p.x() : 0.0,
                               carried ? weight[j] * p.z() : 0.0, mass[j]);
  }
  for (int j = style_->n_joints - 1; j >= 0; --j) {
    const int k = style_->joint_above[j];
    if (k < 0) continue;
    JointPair& below = joints_.pair(j);
    JointPair& above = joints_.pair(k);
    above.mx[k & 1] += below.mx[j & 1];
    above.mz[k & 1] += below.mz[j & 1];
  }
  joints_.gravity();
  for (int j = 0; j < style_->n_joints; ++j) {
    const Vec3 g = joints_.gravity_torque(j);
    gravity_[j] = g;
    tau_[j] += g;
  }
  if (trace_) trace_torques(TorqueStage::kGravity);
}

// rate limit against the torques applied last step (docs/controller.md#rate-limit)
void WalkController::rate_limit(Vec3* torques_out) {
  if (s_.has_applied)
    rate_limit_toward(s_.applied.data()->data(), tau_.data()->data(), 3 * style_->n_joints, kRateLimit);
  else
    std::copy(tau_.begin(), tau_.end(), s_.applied.begin());
  std::copy(s_.applied.begin(), s_.applied.end(), torques_out);
  s_.has_applied = true;
  if (trace_) trace_torques(TorqueStage::kApplied);
}

void WalkController::compute(const BodyState* bodies, const Contact* contacts, int n_contacts, Vec3* torques_out,
                             bool same_bodies) {
  behaviour_step(bodies);
  if (!(same_bodies && refreshed_)) refresh(bodies);  // the same bodies give the same H, COM, d and v
  read_contacts(bodies, contacts, n_contacts);
  evaluate_targets();
  swing_leg_ik(bodies);
  pd_torques(bodies);
  bubble_torques();
  gravity_compensation(bodies);
  if (trace_) trace_torques(TorqueStage::kBeforeVirtualForce);

  // virtual force (docs/controller.md, Q14: any contact of the previous step switches it on)
  root_feedforward_ = Vec3::Zero();
  if (has_contacts_) virtual_force(bodies);
  if (trace_) trace_torques(TorqueStage::kAfterVirtualForce);

  root_control(bodies);
  if (trace_) trace_torques(TorqueStage::kFinal);

  rate_limit(torques_out);
}

void WalkController::post_step(const BodyState* bodies, const Contact* contacts, int n_contacts, double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("WalkController::post_step: expected dt > 0 s, got " + std::to_string(dt));
  s_.phase += dt / s_.state_duration;
  const int sw = 1 - s_.stance;
  double swing_force = 0.0;
  for (int i = 0; i < n_contacts; ++i) {
    const int b = contacts[i].body;
    if (b >= 0 && b < style_->n_bodies && style_->foot_side[b] == sw) swing_force += contacts[i].force.y();
  }
  const bool transition =
      (s_.phase > kMinTransitionPhase && std::abs(swing_force) > kMinSwingFootForce) || s_.phase >= 1.0;
  if (transition) {
    s_.stance = sw;
    s_.phase = 0.0;
    ++s_.cycle;
  }
  refresh(bodies);
  refreshed_ = true;
  if (transition) transition_plan(bodies);
}

}  // namespace locotest
