// The mjSpec of every character (bodies at their CM frames, geoms, hinge chains or ball joints, stops), the
// ids of the compiled objects, and the check that the compiled model carries the character's figures exactly.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <utility>
#include <vector>

#include "locotest/core/terrain.h"
#include "locotest/engines/mujoco/mj_character.h"
#include "locotest/engines/mujoco/mj_options.h"

namespace locotest::mj {

/// The spec elements of one character while its model is being built (their compiled ids come after).
struct Built {
  std::vector<mjsBody*> bodies;
  std::vector<std::array<mjsJoint*, 3>> joints;
  mjsJoint* root_joint = nullptr;
  std::vector<std::pair<mjsGeom*, int>> geoms;
};

/// Bytes of the mjData arena (contacts, constraint rows, solver stack) for these characters in one model:
/// 512 KB for one, more for a shared world; see mj_build.cc for the measured peaks it is sized on.
mjtSize arena_bytes(const std::vector<MjCharacter>& chars, const MjSettings& s);

/// Fills an empty spec with the ground, the terrain and every character (a fixed one welded where states[c]
/// puts its root), compiled for the step dt; built[c] receives the spec elements of character c.
void build_spec(mjSpec* spec, const std::vector<MjCharacter>& chars, const Terrain& terrain, const MjSettings& s,
                double dt, const std::vector<std::vector<BodyState>>& states, std::vector<Built>* built);

/// After compilation: each character's body, joint and dof ids, its soft stops, and per geom the character
/// and body it belongs to (-1 for the ground).
void assign_ids(const mjModel* m, const std::vector<Built>& built, const MjSettings& s,
                std::vector<MjCharacter>& chars, std::vector<int>* geom_char, std::vector<int>* geom_body);

/// Throws std::runtime_error unless the compiled model carries the characters' figures exactly: masses,
/// inertias, CM frames, joints.
void verify_model(const mjModel* m, const std::vector<MjCharacter>& chars);

}  // namespace locotest::mj
