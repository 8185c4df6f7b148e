// The generalized biped walking controller of Coros, Beaudoin & van de Panne (2010), as cartwheel-3d
// runs it: a one-state-per-step FSM, style trajectories, swing-leg IK with inverted-pendulum foot
// placement, PD tracking, gravity compensation, a virtual COM force and root control through the
// stance hip, under a behaviour layer that turns speed / step / heading requests into settings.
// WalkController composes the two halves, as the original keeps them: the BehaviourController (the plan) and
// the PoseController (the torques), over one WalkControllerState.
// Engine-neutral: it reads body states and contacts, and writes joint torques. docs/controller.md describes
// every stage, formula and kept quirk (comments cite its headings as docs/controller.md#<anchor> and its
// quirks as docs/controller.md, Qn); docs/controller_format.md describes the style files.
#pragma once

#include <memory>
#include <string>

#include "locotest/controller/behaviour_controller.h"
#include "locotest/controller/compiled_style.h"
#include "locotest/controller/control_math.h"
#include "locotest/controller/controller_spec.h"
#include "locotest/controller/controller_trace.h"
#include "locotest/controller/pose_controller.h"
#include "locotest/controller/walk_state.h"
#include "locotest/core/character_model.h"
#include "locotest/core/contact.h"
#include "locotest/core/math.h"

namespace locotest {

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

  /// The PD mode and the physics step (docs/controller.md#pd-modes); "explicit" is the original.
  /// @throws std::invalid_argument if dt is not positive and finite
  void set_pd_mode(PdMode mode, double dt) { pose_.set_pd_mode(mode, dt); }
  PdMode pd_mode() const { return pose_.pd_mode(); }
  /// With pd="engine": the joint drives of the last compute (the torques it wrote are the rest).
  const std::vector<JointDrive>& drives() const { return pose_.drives(); }

  /// Attaches a trace that compute() fills (nullptr detaches). Not owned; resized here.
  void set_trace(WalkControllerTrace* trace);

  /// The world oracle, docs/controller.md#terrain: the terrain the unplanned-for height and the adaptations
  /// read (nullptr or the empty terrain: flat ground, where neither runs). Not owned; outlives the controller.
  void set_terrain(const Terrain* terrain) { behaviour_.set_terrain(terrain); }
  /// The project's terrain adaptations (off by default), docs/controller.md#terrain.
  void set_terrain_adaptation(const TerrainAdaptation& a) { behaviour_.set_terrain_adaptation(a); }
  const TerrainAdaptation& terrain_adaptation() const { return behaviour_.terrain_adaptation(); }

 private:
  WalkControllerState initial_state() const;  // left stance, phase 0, the style's default requests

  // the style compiled for this character's model, shared with every character that walks it
  std::shared_ptr<const CompiledStyle> style_;

  // state carried between steps
  WalkControllerState s_;

  PoseController pose_;            // low level: targets, IK, PD and the other torques
  BehaviourController behaviour_;  // the plan the pose controller tracks
  bool refreshed_ = false;  // H, COM, d and v are those of the bodies the last post_step or reset saw
};

}  // namespace locotest
