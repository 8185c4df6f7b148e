// What the walking controller does about ground that is not flat (docs/controller.md#terrain): the original's
// unplanned-for height, always on where a World has terrain, and the project's own adaptations, off unless
// asked for (World.add_character(..., terrain_adaptation=...)).
#pragma once

namespace locotest {

/// The controller's terrain adaptations beyond the original's term. All zero / false (the default) is the
/// original controller. On the empty terrain (the flat ground plane at y = 0) none of them runs.
struct TerrainAdaptation {
  /// swing-foot heights measured from the ground: the height curve rides on the terrain under the swing start
  /// and under the predicted foothold (blended over the phase), and never below the terrain 0.1 s ahead of
  /// the swing foot; this replaces the original's 1.5 x term
  bool swing_from_ground = false;
  /// how far beyond the predicted foothold (m, along the heading) the swing foot must clear the ground: about
  /// the toes' reach
  double toe_margin = 0.1;
  /// sagittal torso lean (rad) added per rad of ground slope along the heading under the COM (SIMBICON-style)
  double lean_per_slope = 0.0;
  /// share of m g sin(slope) added to the sagittal virtual force (uphill: forward)
  double slope_force = 0.0;
  /// the slope is the gentler of the ground's gradients over this far (m) ahead of and behind the COM (0 when
  /// they disagree in sign), so the level treads of a staircase and an edge between them read as no slope
  double slope_base = 0.1;

  bool any() const { return swing_from_ground || lean_per_slope != 0.0 || slope_force != 0.0; }
};

}  // namespace locotest
