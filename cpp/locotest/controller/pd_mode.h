// How the controller's joint PD is integrated (docs/controller.md#pd-modes): the original's explicit torques,
// the engine-neutral stable PD of Tan, Liu & Turk (2011), or each engine's own implicit drive.
#pragma once

#include <stdexcept>
#include <string>

namespace locotest {

enum class PdMode { kExplicit, kStable, kEngine };

inline const char* pd_mode_name(PdMode m) {
  switch (m) {
    case PdMode::kStable: return "stable";
    case PdMode::kEngine: return "engine";
    default: return "explicit";
  }
}

/// @throws std::invalid_argument naming the accepted modes
inline PdMode parse_pd_mode(const std::string& s) {
  if (s == "explicit") return PdMode::kExplicit;
  if (s == "stable") return PdMode::kStable;
  if (s == "engine") return PdMode::kEngine;
  throw std::invalid_argument("unknown pd mode '" + s + "'; expected one of: explicit, stable, engine");
}

}  // namespace locotest
