// The generalized biped walking controller of Coros, Beaudoin & van de Panne (2010), as cartwheel-3d
// runs it: a one-state-per-step FSM, style trajectories, swing-leg IK with inverted-pendulum foot
// placement, PD tracking, gravity compensation, a virtual COM force and root control through the
// stance hip, under a behaviour layer that turns speed / step / heading requests into settings.
// Engine-neutral: it reads body states and contacts, and writes joint torques. docs/controller.md describes
// every stage, formula and kept quirk (comments cite its headings as docs/controller.md#<anchor> and its
// quirks as docs/controller.md, Qn); docs/controller_format.md describes the style files.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "locotest/controller/compiled_style.h"
#include "locotest/controller/control_math.h"
#include "locotest/controller/controller_spec.h"
#include "locotest/controller/controller_trace.h"
#include "locotest/core/character_model.h"
#include "locotest/core/contact.h"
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

class WalkController {
 public:
  /// Binds a style to a character. The character must have the biped's joint names (lHip, rHip, lKnee,
  /// rKnee, lAnkle, rAnkle, pelvis_lowerback, lowerback_torso) in a parent-before-child joint order.
  /// @throws std::invalid_argument when a joint of the style is missing in the character, a joint of the
  ///         character has no gains in the style, or a joint or body the controller needs is missing
  WalkController(const CharacterModel& model, const ControllerSpec& spec);
  /// Binds a style compiled once (CompiledStyle::compile) and shared with other characters of the same model.
  /// @throws std::invalid_argument if style is null
  explicit WalkController(std::shared_ptr<const CompiledStyle> style);

  /// Start-up (docs/controller.md#start-up): left stance, phase 0, the style's default requests, one
  /// transition plan. @param bodies n_bodies() states in the character's body order
  void reset(const BodyState* bodies);

  /// One control computation, before the physics step: behaviour plan, targets, IK, PD, bubbling,
  /// gravity compensation, virtual force, root control, rate limit. Does not allocate.
  /// @param bodies n_bodies() body states
  /// @param contacts the contacts of the PREVIOUS physics step (empty before the first)
  /// @param torques_out n_joints() world torques; the engine applies +tau to the parent, -tau to the child
  /// @param same_bodies true when `bodies` hold exactly what the last post_step (or reset) was given: H, the
  ///        COM, d and v it refreshed then stand, unless set_state replaced them since
  void compute(const BodyState* bodies, const Contact* contacts, int n_contacts, Vec3* torques_out,
               bool same_bodies = false);

  /// After the physics step: phase += dt / T, transition test with the new contacts, refresh of H, d, v,
  /// and the behaviour's transition plan on a stance change. Does not allocate.
  /// @throws std::invalid_argument if dt is not positive and finite
  void post_step(const BodyState* bodies, const Contact* contacts, int n_contacts, double dt);

  // behaviour-layer requests; each setter throws std::invalid_argument on a non-finite value
  void set_speed(double v);
  double speed() const { return s_.requests.speed; }
  void set_sideways_speed(double v);
  double sideways_speed() const { return s_.requests.sideways_speed; }
  /// Requests a heading (rad about +y). Small turns (< 1 rad) start now, larger ones at the next stance change.
  void set_heading(double psi);
  double heading() const { return s_.requests.heading; }
  void set_step_width(double w);  ///< @throws std::invalid_argument if w < 0
  double step_width() const { return s_.requests.step_width; }
  void set_cycle_duration(double t);  ///< @throws std::invalid_argument if t <= 0
  double cycle_duration() const { return s_.requests.cycle_duration; }
  void set_step_height(double h);
  double step_height() const { return s_.requests.step_height; }
  void set_upper_body_pose(double lean_sagittal, double lean_coronal, double twist);
  void set_knee_bend(double angle);
  void set_duck_foot(double angle);
  const WalkRequests& requests() const { return s_.requests; }

  double phase() const { return s_.phase; }
  int stance() const { return s_.stance; }  ///< 0 left, 1 right
  int cycle() const { return s_.cycle; }    ///< completed steps
  double state_duration() const { return s_.state_duration; }
  double heading_now() const;               ///< heading angle of the character frame H, rad
  double desired_heading() const { return s_.desired_heading; }
  bool turning() const { return s_.turning; }
  const Vec3& com() const { return s_.com; }
  const Vec3& d() const { return s_.d; }
  const Vec3& v() const { return s_.v; }

  int n_bodies() const { return style_->n_bodies; }
  int n_joints() const { return style_->n_joints; }
  const std::string& style_name() const { return style_->style_name; }
  double total_mass() const { return style_->total_mass; }
  const std::shared_ptr<const CompiledStyle>& style() const { return style_; }

  WalkControllerState state() const { return s_; }
  /// @throws std::invalid_argument if the per-joint vectors do not have n_joints() entries
  void set_state(const WalkControllerState& s);

  /// Attaches a trace that compute() fills (nullptr detaches). Not owned; resized here.
  void set_trace(WalkControllerTrace* trace);

 private:
  // the last angle of one trajectory component, and the rotation by it: most curves are a single knot, so the
  // angle repeats step after step
  struct ComponentMemo {
    uint64_t last_theta_bits = 0;
    bool has_last = false;
    Quat last_rotation = Quat::Identity();
  };
  // the product of a trajectory's components' last rotations
  struct TrajectoryMemo {
    Quat last_target = Quat::Identity();
    bool has_last_target = false;
  };
  // the last value of a pure function of one angle (most steps ask for the same one again)
  template <typename T>
  struct AngleMemo {
    template <typename F>
    const T& get(double a, F f) {
      uint64_t bits;
      std::memcpy(&bits, &a, sizeof bits);
      if (!valid || bits != last_bits) {
        value = f(a);
        last_bits = bits;
        valid = true;
      }
      return value;
    }
    uint64_t last_bits = 0;
    bool valid = false;
    T value{};
  };

  WalkControllerState initial_state() const;  // left stance, phase 0, the style's default requests
  static Vec3 leg_plane_normal(double angle);  // the swing leg's plane, turned by `angle` about +y

  // the trace (set_trace): each stage hands what it computed, in one call, to one of these
  // (walk_controller_trace.cc); nothing here runs without a trace attached
  enum class TorqueStage { kBubbled, kGravity, kBeforeVirtualForce, kAfterVirtualForce, kFinal, kApplied };
  void trace_torques(TorqueStage stage);
  void trace_contacts(int n_contacts);
  void trace_plan(const Vec3& swing_start_before, bool swing_start_refreshed);
  void trace_targets(double phase, bool swing_hip_has_trajectory);
  void trace_swing_leg_ik(double phase, const Vec3& now, const Vec3& future, const Vec3& target_in_pelvis,
                          const Vec3& future_target_in_pelvis, const Vec3& hip_point_velocity, const Vec3& normal);
  void trace_pd(const BodyState* bodies);
  void trace_virtual_force(const Vec3& f_world, const Vec3& f_character, const Vec3& ankle_position, const Vec3& f1,
                           const Vec3& ankle_unfiltered, const int (&joints)[5], const Vec3 (&added)[5]);
  void trace_root_control(const BodyState* bodies, double strength, const Quat& target, const Vec3& root_pd,
                          const Vec3& root, const Vec3& makeup, const Vec3& stance_before_damping,
                          const Vec3& damping, const Vec3 (&in_thigh)[2]);

  // behaviour layer (docs/controller.md#behaviour-plan, docs/controller.md#turning)
  void behaviour_step(const BodyState* bodies);
  void transition_plan(const BodyState* bodies);
  Vec3 swing_estimate(const BodyState* bodies, const Vec3& com, double phase, SwingEstimateTrace* tr);
  double coronal_step(double step_x);
  double panic_level() const;
  bool leg_crossing(const BodyState* bodies, const Vec3& step) const;
  void set_pose_offsets(double lean_sagittal, double lean_coronal, double twist);
  void request_heading(double psi);
  void start_turn(double psi);
  void turn_step();

  // low-level controller (docs/controller.md#one-step-in-order)
  void refresh(const BodyState* bodies);
  void read_contacts(const BodyState* bodies, const Contact* contacts, int n);
  void evaluate_targets();
  void swing_leg_ik(const BodyState* bodies);
  void pd_torques(const BodyState* bodies);
  void bubble_torques();
  void gravity_compensation(const BodyState* bodies);
  void rate_limit(Vec3* torques_out);
  Vec3 swing_target(double t, const Vec3& com) const;
  void virtual_force(const BodyState* bodies);
  Vec3 ankle_filter(const BodyState* bodies, const Vec3& tau) const;
  void root_control(const BodyState* bodies);
  Vec3 joint_position_from_parent(const BodyState* bodies, int j) const {
    const BodyState& p = bodies[style_->parent[j]];
    return p.position + rotate(p.orientation, style_->anchor_parent[j]);
  }
  Vec3 joint_position_from_child(const BodyState* bodies, int j) const {
    const BodyState& c = bodies[style_->child[j]];
    return c.position + rotate(c.orientation, style_->anchor_child[j]);
  }

  // the style compiled for this character's model, shared with every character that walks it
  std::shared_ptr<const CompiledStyle> style_;

  // written by the behaviour layer: per component, the offset added to its angle
  std::vector<double> offsets_;
  std::vector<ComponentMemo> component_memo_;    // per component
  std::vector<TrajectoryMemo> trajectory_memo_;  // per trajectory

  // state carried between steps
  WalkControllerState s_;

  // per-step scratch, preallocated
  JointBatch joints_;  // per-joint lanes of the PD law and gravity compensation
  std::vector<Quat> q_target_;
  std::vector<Vec3> omega_d_;
  std::vector<char> character_frame_;
  std::vector<Vec3> tau_, gravity_;
  AngleMemo<Vec3> leg_plane_normal_;
  AngleMemo<Quat> desired_heading_q_;
  Quat root_target_ = Quat::Identity();
  double root_strength_ = 1.0;
  double panic_height_ = 0.0;
  Vec3 foot_force_[2];
  bool heel_[2] = {false, false}, toe_[2] = {false, false};
  double weight_ratio_ = -1.0;
  Vec3 root_feedforward_ = Vec3::Zero();
  bool has_contacts_ = false;
  bool refreshed_ = false;  // H, COM, d and v are those of the bodies the last post_step or reset saw

  WalkControllerTrace* trace_ = nullptr;
};

}  // namespace locotest
