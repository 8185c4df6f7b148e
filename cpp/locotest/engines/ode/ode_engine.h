// ODE adapter: dWorldStep ("ode") and dWorldQuickStep ("ode-quick") with the original's world set-up.
#pragma once

#include "locotest/engine/registry.h"

namespace locotest {

/// @param quick true for dWorldQuickStep (PGS, "ode-quick"), false for dWorldStep (Dantzig LCP, "ode").
/// ode-quick's details() say how its worlds draw quickstep's random row order: "per-thread streams" when
/// they step in parallel, else "serialised: <why>" (one world's quickstep at a time).
EngineDescription describe_ode_engine(bool quick);

}  // namespace locotest
