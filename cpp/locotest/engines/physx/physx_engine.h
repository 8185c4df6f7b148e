// PhysX 5 adapter (the headers and libsapien.so of the pinned sapien wheel): "physx", the study's maximal
// coordinates (one rigid dynamic per body, D6 joints between them, a static ground plane).
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// "physx" (articulation false) or "physx-articulation" (the same character as one reduced-coordinate
/// articulation); their options are listed in docs/engines.md.
EngineDescription describe_physx_engine(bool articulation);

}  // namespace locotest
