// ODE adapter: dWorldStep ("ode") and dWorldQuickStep ("ode-quick") with the original's world set-up.
#pragma once

#include <memory>
#include <string>

#include "locotest/engine/engine.h"

namespace locotest {

/// @param quick true for dWorldQuickStep (PGS), false for dWorldStep (Dantzig LCP)
/// @throws std::invalid_argument for an unknown or ill-typed option
std::unique_ptr<Engine> make_ode_engine(const OptionMap& options, bool quick);

/// How ode-quick worlds draw quickstep's random row order: "per-thread streams" when they step in
/// parallel, else "serialised: <why>" (one world's quickstep at a time).
std::string ode_quickstep_rng();

}  // namespace locotest
