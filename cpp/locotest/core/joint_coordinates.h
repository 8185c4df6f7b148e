// Joint coordinates read from body orientations, the same way for every engine.
#pragma once

#include "locotest/core/character_model.h"

namespace locotest {

/// Child-relative coordinates of one joint (up to three; unused ones are 0):
/// hinge: the rotation about +axis; universal: (alpha about a, beta about b);
/// ball: (phi0, phi1, phi2) with q_rel = Q(phi0, swing1) Q(phi1, swing2) Q(phi2, twist).
Vec3 joint_coordinates(const CharacterModel& m, int joint, const Quat& q_parent, const Quat& q_child);

/// The range each coordinate of joint_coordinates may take, in the same convention (lo in .col(0), hi in .col(1)).
/// Unused coordinates get [0, 0].
Eigen::Matrix<double, 3, 2> joint_coordinate_limits(const CharacterModel& m, int joint);

}  // namespace locotest
