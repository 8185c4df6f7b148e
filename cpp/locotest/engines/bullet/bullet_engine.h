// Bullet adapter: btDiscreteDynamicsWorld with btSequentialImpulseConstraintSolver, set up to behave like the
// original's ODE world (joint semantics, soft ball-joint stops, soft contacts, contact force read-back).
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// "bullet": its options (iterations, erp, contact_erp, split_impulse, ...) are listed in docs/engines.md.
EngineDescription describe_bullet_engine();

}  // namespace locotest
