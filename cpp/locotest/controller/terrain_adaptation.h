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
  /// sagittal torso lean (rad) added per rad of ground slope along the heading under the COM (SIMBICON-style)
  double lean_per_slope = 0.0;
  /// share of m g sin(slope) added to the sagittal virtual force (uphill: forward)
  double slope_force = 0.0;

  bool any() const { return swing_from_ground || lean_per_slope != 0.0 || slope_force != 0.0; }
};

}  // namespace locotest
