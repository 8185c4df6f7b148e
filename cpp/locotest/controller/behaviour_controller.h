// The behaviour half of the walking controller (docs/controller.md#behaviour-plan, docs/controller.md#turning),
// the original's behaviour controller: it turns the speed, step and heading requests into the plan the
// PoseController tracks: the swing foot's path from the inverted pendulum (speed and width adjustments, leg
// crossing avoidance), the panic height, the upper-body and knee offsets, the leg plane, the desired heading
// and velocities, and the turns. WalkController composes the two.
#pragma once

#include "locotest/controller/compiled_style.h"
#include "locotest/controller/controller_trace.h"
#include "locotest/controller/pose_controller.h"
#include "locotest/controller/terrain_adaptation.h"
#include "locotest/controller/walk_state.h"
#include "locotest/core/math.h"
#include "locotest/core/terrain.h"

namespace locotest {

class BehaviourController {
 public:
  /// @param style not owned; outlives the controller (WalkController holds it)
  explicit BehaviourController(const CompiledStyle* style) : style_(style) {}

  /// The per-step plan, before the torques, from the state the previous post-step refreshed; writes the
  /// pose controller's offsets and panic height.
  void step(WalkControllerState& s, PoseController& pose, const BodyState* bodies);
  /// At every stance change (and once at start-up), docs/controller.md#transition-plan.
  void transition_plan(WalkControllerState& s, const BodyState* bodies) const;
  /// A heading request, rad about +y (docs/controller.md#turning): a small turn starts now, a large one at the
  /// next stance change.
  void request_heading(WalkControllerState& s, double psi) const;

  /// Attaches a trace (nullptr detaches); sized by the caller.
  void set_trace(WalkControllerTrace* trace) { trace_ = trace; }

  /// The world oracle (docs/controller.md#terrain): the terrain whose height the unplanned-for height and
  /// the adaptations read; nullptr or the empty terrain is flat ground, where neither runs. Not owned.
  void set_terrain(const Terrain* terrain) { terrain_ = terrain && !terrain->empty() ? terrain : nullptr; }
  void set_terrain_adaptation(const TerrainAdaptation& a) { adaptation_ = a; }
  const TerrainAdaptation& terrain_adaptation() const { return adaptation_; }

 private:
  Vec3 swing_estimate(WalkControllerState& s, const BodyState* bodies, const Vec3& com, double phase,
                      SwingEstimateTrace* tr, Vec3* step_out = nullptr) const;
  // on terrain: the height added to the swing-foot target, and the adaptations' lean and force
  void terrain_plan(const WalkControllerState& s, PoseController& pose, const BodyState* bodies,
                    const Vec3& foothold);
  double coronal_step(WalkControllerState& s, double step_x) const;
  double panic_level(const WalkControllerState& s) const;
  bool leg_crossing(const WalkControllerState& s, const BodyState* bodies, const Vec3& step) const;
  void set_pose_offsets(const WalkControllerState& s, PoseController& pose, double lean_sagittal,
                        double lean_coronal, double twist) const;
  void start_turn(WalkControllerState& s, double psi) const;
  void turn_step(WalkControllerState& s, PoseController& pose) const;
  // what step() planned, to the trace (walk_controller_trace.cc)
  void trace_plan(const WalkControllerState& s, const PoseController& pose, const Vec3& swing_start_before,
                  bool swing_start_refreshed);

  const CompiledStyle* style_;
  WalkControllerTrace* trace_ = nullptr;
  const Terrain* terrain_ = nullptr;
  TerrainAdaptation adaptation_;
  double terrain_lean_ = 0.0;  // the adaptation's sagittal lean of this step
  Vec3 unplanned_probe_ = Vec3::Zero();  // where the unplanned-for height was read (trace)
};

}  // namespace locotest
