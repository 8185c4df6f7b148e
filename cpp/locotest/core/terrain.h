// Static ground that is not flat: boxes and half-spaces beside the ground plane, as every engine builds them.
#pragma once

#include <string>
#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/math.h"

namespace locotest {

/// A static box: its centre, its orientation (box frame to world) and its full lengths along its own axes.
struct TerrainBox {
  Vec3 center = Vec3::Zero();
  Quat orientation = Quat::Identity();
  Vec3 size = Vec3::Ones();
};

/// A static half-space: everything on the side of the plane opposite its unit normal is solid,
/// {x : (x - point) . normal <= 0}. The normal points up (normal.y >= cos 60 deg).
struct TerrainPlane {
  Vec3 normal = Vec3::UnitY();
  Vec3 point = Vec3::Zero();
};

/// Everything static a World holds besides its characters. The default (the empty terrain) is the flat
/// ground plane y = 0 and nothing else. Every piece has the ground's surface: the friction, restitution and
/// contact softness of the character file's "ground".
struct Terrain {
  /// height of the ground plane (m); below 0 for ground that falls away from the start (a slope down)
  double ground_height = 0.0;
  std::vector<TerrainBox> boxes;
  std::vector<TerrainPlane> planes;

  /// true for the flat ground plane at y = 0 alone
  bool empty() const { return boxes.empty() && planes.empty() && ground_height == 0.0; }

  /// @throws std::invalid_argument naming the piece, the value and the allowed range: a non-finite number, a box
  /// size <= 0 or over 1000 m, a zero quaternion, a plane normal of zero length or steeper than 60 degrees
  void validate() const;

  /// The highest solid point on the vertical line through (x, z): the top of the terrain there (m).
  double height_at(double x, double z) const;

  /// The deepest overlap of any collision shape of a character in this pose with any terrain piece (the ground
  /// plane included), as a message naming the body and the piece; empty when none goes deeper than `tolerance`
  /// metres.
  std::string overlap(const CharacterModel& model, const std::vector<BodyState>& pose, double tolerance) const;
};

}  // namespace locotest
