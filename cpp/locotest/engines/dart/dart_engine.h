// DART adapter: each character as one dart::dynamics::Skeleton (reduced coordinates) in one DART world.
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// "dart": DART 6.12 from Debian (libdart-dev), Featherstone dynamics with a boxed-LCP contact solver. Its
/// options (LCP solver, collision detector, contact and limit error reduction, ...) are declared once in
/// dart_engine.cc; docs/engines.md lists them.
EngineDescription describe_dart_engine();

}  // namespace locotest
