// The low-level half of the walking controller (docs/controller.md#one-step-in-order), the original's pose
// controller: the finite-state machine's phase and stance, the character frame, COM, d and v, joint targets
// from the style's trajectories plus the behaviour layer's offsets, swing-leg IK, PD torques, bubbling,
// gravity compensation, the virtual COM force, root control through the hips, and the rate limit.
// WalkController composes it with the BehaviourController, which writes its inputs.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "locotest/controller/compiled_style.h"
#include "locotest/controller/control_math.h"
#include "locotest/controller/controller_trace.h"
#include "locotest/controller/walk_state.h"
#include "locotest/controller/pd_mode.h"
#include "locotest/core/contact.h"
#include "locotest/core/math.h"
#include "locotest/core/joint_drive_target.h"

namespace locotest {

struct StablePdWork;  // pose_controller_stable.cc

class PoseController {
 public:
  /// docs/controller.md, Q13: look-ahead of the IK and of the behaviour layer's swing estimate, s
  static constexpr double kLookAhead = 0.001;

  /// @param style not owned; outlives the controller (WalkController holds it)
  explicit PoseController(const CompiledStyle* style);
  ~PoseController();
  PoseController(PoseController&&) noexcept;
  PoseController& operator=(PoseController&&) noexcept;

  /// The PD mode (docs/controller.md#pd-modes) and the physics step it integrates over; "stable" lays out its
  /// dynamics here, once, so that compute() does not allocate.
  /// @throws std::invalid_argument if dt is not positive and finite
  void set_pd_mode(PdMode mode, double dt);
  PdMode pd_mode() const { return pd_mode_; }
  /// With pd="engine": the joint drives of the last compute (each joint's own PD, for the engine to integrate);
  /// the torques compute() wrote are then the others only.
  const std::vector<JointDrive>& drives() const { return drives_; }

  /// Character frame, whole-body COM, d and v of `bodies` into s (docs/controller.md#the-character-frame-d-and-v).
  void refresh(WalkControllerState& s, const BodyState* bodies) const;
  /// One torque computation from the plan in s: contacts, targets, IK, PD, bubbling, gravity compensation,
  /// virtual force, root control, rate limit. @param torques_out n_joints world torques
  void compute(WalkControllerState& s, const BodyState* bodies, const Contact* contacts, int n_contacts,
               Vec3* torques_out);
  /// phase += dt / T and the transition test with the step's contacts; a transition swaps the stance.
  /// @returns whether the stance changed
  bool advance(WalkControllerState& s, const Contact* contacts, int n_contacts, double dt) const;

  // what the behaviour layer writes (docs/controller.md#behaviour-plan): per trajectory component, the offset
  // added to its angle, and the swing foot's panic height
  void clear_offsets() { std::fill(offsets_.begin(), offsets_.end(), 0.0); }
  void set_offset(int component, double value) { offsets_[size_t(component)] = value; }
  void set_panic_height(double h) { panic_height_ = h; }
  double panic_height() const { return panic_height_; }
  // on terrain (docs/controller.md#terrain): the unplanned-for height added to the swing-foot target, and the
  // slope adaptation's sagittal virtual force (N, character frame)
  void set_unplanned_height(double h) { unplanned_height_ = h; }
  double unplanned_height() const { return unplanned_height_; }
  void set_slope_force(double f) { slope_force_ = f; }
  double slope_force() const { return slope_force_; }

  /// The swing leg's plane normal, turned by `angle` about +y.
  static Vec3 leg_plane_normal(double angle);
  /// Joint j's point as its child body carries it.
  Vec3 joint_position_from_child(const BodyState* bodies, int j) const {
    const BodyState& c = bodies[style_->child[j]];
    return c.position + rotate(c.orientation, style_->anchor_child[j]);
  }

  /// Attaches a trace (nullptr detaches); sized by the caller.
  void set_trace(WalkControllerTrace* trace) { trace_ = trace; }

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

  // the trace (set_trace): each stage hands what it computed, in one call, to one of these
  // (walk_controller_trace.cc); nothing here runs without a trace attached
  enum class TorqueStage { kBubbled, kGravity, kBeforeVirtualForce, kAfterVirtualForce, kFinal, kApplied };
  void trace_torques(const WalkControllerState& s, TorqueStage stage);
  void trace_contacts(const WalkControllerState& s, int n_contacts);
  void trace_targets(const WalkControllerState& s, double phase, bool swing_hip_has_trajectory);
  void trace_swing_leg_ik(const WalkControllerState& s, double phase, const Vec3& now, const Vec3& future,
                          const Vec3& target_in_pelvis, const Vec3& future_target_in_pelvis,
                          const Vec3& hip_point_velocity, const Vec3& normal);
  void trace_pd(const WalkControllerState& s, const BodyState* bodies);
  void trace_virtual_force(const WalkControllerState& s, const Vec3& f_world, const Vec3& f_character,
                           const Vec3& ankle_position, const Vec3& f1, const Vec3& ankle_unfiltered,
                           const int (&joints)[5], const Vec3 (&added)[5]);
  void trace_root_control(const WalkControllerState& s, const BodyState* bodies, double strength,
                          const Quat& target, const Vec3& root_pd, const Vec3& root, const Vec3& makeup,
                          const Vec3& stance_before_damping, const Vec3& damping, const Vec3 (&in_thigh)[2]);

  void read_contacts(const WalkControllerState& s, const BodyState* bodies, const Contact* contacts, int n);
  void evaluate_targets(WalkControllerState& s);
  void swing_leg_ik(const WalkControllerState& s, const BodyState* bodies);
  void pd_torques(const WalkControllerState& s, const BodyState* bodies);
  void bubble_torques(const WalkControllerState& s);
  void gravity_compensation(const WalkControllerState& s, const BodyState* bodies);
  void rate_limit(WalkControllerState& s, Vec3* torques_out);
  Vec3 swing_target(const WalkControllerState& s, double t, const Vec3& com) const;
  void virtual_force(const WalkControllerState& s, const BodyState* bodies);
  Vec3 ankle_filter(const WalkControllerState& s, const BodyState* bodies, const Vec3& tau) const;
  /// @param root_pd the root's PD torque (world) when the caller computed it (stable PD); null: the law's own
  void root_control(const WalkControllerState& s, const BodyState* bodies, const Vec3* root_pd = nullptr);
  // pd="stable" (pose_controller_stable.cc): the PD torques at the next state, the rest as the original
  void compute_stable(WalkControllerState& s, const BodyState* bodies, const Contact* contacts, int n_contacts,
                      Vec3* torques_out);
  void stable_predict(const WalkControllerState& s, const BodyState* bodies);
  void stable_solve(const WalkControllerState& s, const BodyState* bodies, const Contact* contacts, int n_contacts);
  void stable_torques(const WalkControllerState& s, const BodyState* bodies, Vec3* root_pd);
  // pd="engine": each joint's PD as a drive, the torques less each joint's own PD
  void engine_drives(const WalkControllerState& s, const BodyState* bodies, Vec3* torques_out);

  const CompiledStyle* style_;

  // written by the behaviour layer: per component, the offset added to its angle
  std::vector<double> offsets_;
  std::vector<ComponentMemo> component_memo_;    // per component
  std::vector<TrajectoryMemo> trajectory_memo_;  // per trajectory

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
  double unplanned_height_ = 0.0, slope_force_ = 0.0;
  Vec3 foot_force_[2];
  bool heel_[2] = {false, false}, toe_[2] = {false, false};
  double weight_ratio_ = -1.0;
  Vec3 root_feedforward_ = Vec3::Zero();
  bool has_contacts_ = false;

  WalkControllerTrace* trace_ = nullptr;

  PdMode pd_mode_ = PdMode::kExplicit;
  double pd_dt_ = 0.0;
  std::unique_ptr<StablePdWork> stable_;
  std::vector<JointDrive> drives_;
  std::vector<Vec3> own_pd_;  // pd="engine": each joint's own PD torque (world), left to the drive
};

}  // namespace locotest
