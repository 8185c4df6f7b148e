// PoseController: the low-level half of the walking controller, from the plan the BehaviourController wrote
// into the WalkControllerState to the joint torques of one step, and the phase and stance changes after it.
#include "locotest/controller/pose_controller.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "locotest/controller/control_math.h"
#include "locotest/controller/stable_pd_work.h"

namespace locotest {
namespace {

// built-in constants of the original core (docs/controller.md#one-step-in-order); the look-ahead is
// PoseController::kLookAhead, which the behaviour layer shares
// docs/controller.md#finite-state-machine-and-phase
constexpr double kMinTransitionPhase = 0.5;
constexpr double kMinSwingFootForce = 20.0;
constexpr double kWeightRatioEps = 1e-10;
// swing-leg IK (docs/controller.md#swing-leg-ik)
constexpr double kIkOmegaClamp = 5.0;
// virtual force and the stance-ankle filter (docs/controller.md#virtual-force, docs/controller.md#stance-ankle-filter)
constexpr double kVfSagittalVelocityGain = 30.0, kVfCoronalPositionGain = 20.0, kVfCoronalVelocityGain = 9.0;
constexpr double kVfClampX = 100.0, kVfClampZ = 60.0;
constexpr double kVfPelvisLowerbackFactor = 0.5, kVfLowerbackTorsoFactor = 0.3;
constexpr double kAnklePhaseMin = 0.2, kAnklePhaseMax = 0.8, kAnkleOpposingOmega = 0.2, kAnkleMaxOmega = 1.0;
constexpr double kAnkleZClamp = 20.0;
// docs/controller.md#rate-limit
constexpr double kRateLimit = 2000.0;

const Vec3 kKneeAxisInThigh(-1.0, 0.0, 0.0);
const Vec3 kDefaultLegPlaneNormal(-1.0, 0.0, 0.0);

Quat yaw_quat(double a) { return axis_angle(a, Vec3::UnitY()); }

Vec3 clamp_each(const Vec3& v, double lim) {
  return Vec3(clampd(v.x(), -lim, lim), clampd(v.y(), -lim, lim), clampd(v.z(), -lim, lim));
}

}  // namespace

PoseController::PoseController(const CompiledStyle* style) : style_(style) {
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
}

Vec3 PoseController::leg_plane_normal(double angle) { return rotate(yaw_quat(angle), kDefaultLegPlaneNormal); }

void PoseController::compute(WalkControllerState& s, const BodyState* bodies, const Contact* contacts, int n_contacts,
                             Vec3* torques_out) {
  if (pd_mode_ == PdMode::kStable) {
    compute_stable(s, bodies, contacts, n_contacts, torques_out);
    return;
  }
  read_contacts(s, bodies, contacts, n_contacts);
  evaluate_targets(s);
  swing_leg_ik(s, bodies);
  pd_torques(s, bodies);
  bubble_torques(s);
  gravity_compensation(s, bodies);
  if (trace_) trace_torques(s, TorqueStage::kBeforeVirtualForce);

  // virtual force (docs/controller.md, Q14: any contact of the previous step switches it on)
  root_feedforward_ = Vec3::Zero();
  if (has_contacts_) virtual_force(s, bodies);
  if (trace_) trace_torques(s, TorqueStage::kAfterVirtualForce);

  root_control(s, bodies);
  if (trace_) trace_torques(s, TorqueStage::kFinal);

  rate_limit(s, torques_out);
  if (pd_mode_ == PdMode::kEngine) engine_drives(s, bodies, torques_out);
}

bool PoseController::advance(WalkControllerState& s, const Contact* contacts, int n_contacts, double dt) const {
  s.phase += dt / s.state_duration;
  const int sw = 1 - s.stance;
  double swing_force = 0.0;
  for (int i = 0; i < n_contacts; ++i) {
    const int b = contacts[i].body;
    if (b >= 0 && b < style_->n_bodies && style_->foot_side[b] == sw) swing_force += contacts[i].force.y();
  }
  const bool transition =
      (s.phase > kMinTransitionPhase && std::abs(swing_force) > kMinSwingFootForce) || s.phase >= 1.0;
  if (transition) {
    s.stance = sw;
    s.phase = 0.0;
    ++s.cycle;
  }
  return transition;
}

// character frame, whole-body COM, d and v (docs/controller.md#the-character-frame-d-and-v)
void PoseController::refresh(WalkControllerState& s, const BodyState* bodies) const {
  s.heading_frame = heading_of(bodies[style_->root].orientation);
  Vec3 com = Vec3::Zero(), vel = Vec3::Zero();
  for (int b = 0; b < style_->n_bodies; ++b) {
    com += bodies[b].position * style_->mass[b];
    vel += bodies[b].velocity * style_->mass[b];
  }
  s.com = com / style_->total_mass;
  s.com_velocity = vel / style_->total_mass;
  s.d = rotate_inv(s.heading_frame, s.com - bodies[style_->foot[s.stance]].position);
  s.v = rotate_inv(s.heading_frame, s.com_velocity);
}

// per-foot forces (toes included), heel/toe flags in the foot frame, stance weight ratio (docs/controller.md#contacts)
void PoseController::read_contacts(const WalkControllerState& s, const BodyState* bodies, const Contact* contacts,
                                   int n) {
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
  const int st = s.stance;
  const double fs = foot_force_[st].y(), fw = foot_force_[1 - st].y();
  weight_ratio_ = std::abs(fs + fw) < kWeightRatioEps ? -1.0 : fs / (fs + fw);
  if (trace_) trace_contacts(s, n);
}

// targets of every joint and of the root at the current phase (docs/controller.md#targets)
void PoseController::evaluate_targets(WalkControllerState& s) {
  const int st = s.stance;
  const double phase = std::min(s.phase, 1.0);
  const Vec3& d = s.d;
  const Vec3& v = s.v;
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
      s.strength[j] = strength;
      if (j == swing_hip) swing_hip_has_trajectory = true;
    }
  }
  if (trace_) trace_targets(s, phase, swing_hip_has_trajectory);
}

// swing-ankle target at phase t for a COM position (docs/controller.md#swing-ankle-target)
Vec3 PoseController::swing_target(const WalkControllerState& s, double t, const Vec3& com) const {
  const double x = catmull_rom(s.swing_coronal.data(), 2, t);
  const double z = catmull_rom(s.swing_sagittal.data(), 2, t);
  Vec3 p = com + rotate(s.heading_frame, Vec3(x, 0.0, z));
  p.y() = catmull_rom(s.swing_height.data(), 3, t) + panic_height_ + unplanned_height_;
  // docs/controller.md, Q6: the style deltas are world-axis offsets; the coronal one mirrors with the stance
  const double sigma = s.stance == 0 ? 1.0 : -1.0;
  p += Vec3(sigma * catmull_rom(style_->delta_coronal, t), catmull_rom(style_->delta_height, t), catmull_rom(style_->delta_sagittal, t));
  return p;
}

void PoseController::swing_leg_ik(const WalkControllerState& s, const BodyState* bodies) {
  const int sw = 1 - s.stance;
  const int hip = style_->hip[sw], knee = style_->knee[sw], ankle = style_->ankle[sw];
  const double phase = std::min(s.phase, 1.0);
  const Vec3 now = swing_target(s, phase, s.com);
  const Vec3 future = swing_target(s, std::min(phase + kLookAhead, 1.0), s.com + kLookAhead * s.com_velocity);

  const BodyState& pelvis = bodies[style_->root];
  const Vec3& hip_anchor = style_->anchor_parent[hip];
  const Vec3 p = rotate_inv(pelvis.orientation, now - pelvis.position);
  const Vec3 u_hip = pelvis.velocity + pelvis.angular_velocity.cross(rotate(pelvis.orientation, hip_anchor));
  const Vec3 p_future = rotate_inv(pelvis.orientation, future - kLookAhead * u_hip - pelvis.position);
  const Vec3& normal = leg_plane_normal_.get(s.leg_plane_angle, leg_plane_normal);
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

  if (trace_) trace_swing_leg_ik(s, phase, now, future, p, p_future, u_hip, normal);
}

// what of the virtual-force torque the stance ankle may take (docs/controller.md#stance-ankle-filter)
Vec3 PoseController::ankle_filter(const WalkControllerState& s, const BodyState* bodies, const Vec3& tau) const {
  const int st = s.stance;
  const BodyState& foot = bodies[style_->foot[st]];
  Vec3 t = rotate_inv(foot.orientation, tau);
  const Vec3 w = rotate_inv(foot.orientation, foot.angular_velocity);
  if (!toe_[st] || s.phase < kAnklePhaseMin || s.phase > kAnklePhaseMax) t.x() = 0.0;
  if ((w.z() < -kAnkleOpposingOmega && t.z() > 0) || (w.z() > kAnkleOpposingOmega && t.z() < 0)) t.z() = 0.0;
  if (std::abs(w.z()) > kAnkleMaxOmega) t.z() = 0.0;
  if (std::abs(w.x()) > kAnkleMaxOmega) t.x() = 0.0;
  t.z() = clampd(t.z(), -kAnkleZClamp, kAnkleZClamp);
  return rotate(foot.orientation, t);
}

// desired COM force realised through the stance leg and lower back (Jacobian transpose),
// docs/controller.md#virtual-force
void PoseController::virtual_force(const WalkControllerState& s, const BodyState* bodies) {
  const int st = s.stance;
  const Vec3& d = s.d;
  const Vec3& v = s.v;
  const double ax = kVfCoronalPositionGain * (-d.x() + s.coronal_com_offset) +
                    kVfCoronalVelocityGain * (s.desired_coronal_speed - v.x());
  const double az = kVfSagittalVelocityGain * (s.desired_sagittal_speed - v.z());
  Vec3 f_char(style_->total_mass * ax, 0.0, style_->total_mass * az);
  f_char.x() = clampd(f_char.x(), -kVfClampX, kVfClampX);
  f_char.z() = clampd(f_char.z(), -kVfClampZ, kVfClampZ);
  if (slope_force_ != 0.0) f_char.z() += slope_force_;  // the slope adaptation (docs/controller.md#terrain)
  const Vec3 f = rotate(s.heading_frame, f_char);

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
  const Vec3 ankle = ankle_filter(s, bodies, ankle_raw);
  const Vec3 knee = f2.cross(f);
  const Vec3 hip = f3.cross(f);
  const Vec3 back = -kVfPelvisLowerbackFactor * f4.cross(f);
  const Vec3 chest = -kVfLowerbackTorsoFactor * f5.cross(f);
  const Vec3 added[5] = {ankle, knee, hip, back, chest};
  const int joints[5] = {style_->ankle[st], style_->knee[st], style_->hip[st], style_->pelvis_lowerback,
                         style_->lowerback_torso};
  for (int i = 0; i < 5; ++i) tau_[joints[i]] += added[i];
  root_feedforward_ = -hip;

  if (trace_) trace_virtual_force(s, f, f_char, a, f1, ankle_raw, joints, added);
}

// root torque redistributed onto the hips, stance-hip damping, hip clamps (docs/controller.md#root-control)
void PoseController::root_control(const WalkControllerState& s, const BodyState* bodies, const Vec3* given_root_pd) {
  const int st = s.stance;
  const int stance_hip = style_->hip[st], swing_hip = style_->hip[1 - st];
  const BodyState& pelvis = bodies[style_->root];
  const Quat target = desired_heading_q_.get(s.desired_heading, yaw_quat) * root_target_;
  const Vec3 root_pd =
      given_root_pd ? *given_root_pd
                    : rotate(pelvis.orientation, pd_torque_child(pelvis.orientation, target,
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
    trace_root_control(s, bodies, strength, target, root_pd, root, makeup, stance_before_damping, damping, in_thigh);
}

// PD torque of every joint, world frame (docs/controller.md#pd-law). The law runs in the child frame (it clamps there):
// q_p q_r = q_c, so the parent-frame velocities and torque need never be formed. The joints go through the law
// together (JointBatch): gather, one pass over all joints, scatter
void PoseController::pd_torques(const WalkControllerState& s, const BodyState* bodies) {
  const int st = s.stance;
  const int swing_hip = style_->hip[1 - st], swing_knee = style_->knee[1 - st];
  const Quat& h = s.heading_frame;
  for (int j = 0; j < style_->n_joints; ++j) {
    const BodyState& p = bodies[style_->parent[j]];
    const BodyState& c = bodies[style_->child[j]];
    if (character_frame_[j])
      joints_.set_pd_inputs(j, p.orientation, c.orientation, p.orientation.conjugate() * h * q_target_[j],
                            c.angular_velocity, Vec3::Zero(), s.strength[j]);
    else
      joints_.set_pd_inputs(j, p.orientation, c.orientation, q_target_[j], c.angular_velocity - p.angular_velocity,
                            Vec3::Zero(), s.strength[j]);
  }
  // the swing hip and knee are the only joints with a desired velocity (parent frame, from the IK)
  for (int j : {swing_hip, swing_knee}) {
    if (character_frame_[j]) continue;
    const Quat q_r = bodies[style_->parent[j]].orientation.conjugate() * bodies[style_->child[j]].orientation;
    joints_.set_desired_velocity(j, rotate_inv(q_r, omega_d_[j]));
  }
  joints_.pd();
  for (int j = 0; j < style_->n_joints; ++j) tau_[j] = joints_.pd_torque(j);
  if (trace_) trace_pd(s, bodies);
}

// bubbling, except through the stance hip and stance knee (docs/controller.md#bubbling, docs/controller.md, Q8)
void PoseController::bubble_torques(const WalkControllerState& s) {
  const int st = s.stance;
  const int stance_hip = style_->hip[st], stance_knee = style_->knee[st];
  for (int j = style_->n_joints - 1; j >= 0; --j) {
    if (j == stance_hip || j == stance_knee || style_->joint_above[j] < 0) continue;
    tau_[style_->joint_above[j]] += tau_[j];
  }
  if (trace_) trace_torques(s, TorqueStage::kBubbled);
}

// gravity compensation of every body below a non-stance-leg joint (docs/controller.md#gravity-compensation;
// docs/controller.md, Q10: the stance toes count). A joint
// carries sum_b (p_b - joint) x m_b g over the bodies below it = (sum_b m_b p_b - M joint) x g: the sums
// gather from the leaves up (joints are ordered parents first), then one cross product per joint
void PoseController::gravity_compensation(const WalkControllerState& s, const BodyState* bodies) {
  const int st = s.stance;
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
  if (trace_) trace_torques(s, TorqueStage::kGravity);
}

// rate limit against the torques applied last step (docs/controller.md#rate-limit)
void PoseController::rate_limit(WalkControllerState& s, Vec3* torques_out) {
  if (s.has_applied)
    rate_limit_toward(s.applied.data()->data(), tau_.data()->data(), 3 * style_->n_joints, kRateLimit);
  else
    std::copy(tau_.begin(), tau_.end(), s.applied.begin());
  std::copy(s.applied.begin(), s.applied.end(), torques_out);
  s.has_applied = true;
  if (trace_) trace_torques(s, TorqueStage::kApplied);
}

}  // namespace locotest
