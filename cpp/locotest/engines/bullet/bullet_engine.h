// Bullet adapter: btDiscreteDynamicsWorld with btSequentialImpulseConstraintSolver, set up to behave like the
// original's ODE world (joint semantics, soft ball-joint stops, soft contacts, contact force read-back).
#pragma once

#include <memory>

#include "locotest/engine/engine.h"

namespace locotest {

/// @param options Bullet's own knobs (iterations, erp, contact_erp, split_impulse, ...); see docs/engines.md
/// @throws std::invalid_argument for an unknown or ill-typed option, listing the accepted ones
std::unique_ptr<Engine> make_bullet_engine(const OptionMap& options);

}  // namespace locotest
