// PhysX 5 adapters (the headers and libsapien.so of the pinned sapien wheel): "physx", the study's maximal
// coordinates (one rigid dynamic per body, D6 joints), and "physx-articulation", a reduced-coordinate
// articulation of the same character.
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// "physx" (articulation false) or "physx-articulation"; their options are listed in docs/engines.md.
EngineDescription describe_physx_engine(bool articulation);

}  // namespace locotest
