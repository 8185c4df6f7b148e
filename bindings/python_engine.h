// An engine written in Python, behind the C++ Engine interface: each call takes the GIL, converts to and
// from numpy arrays and calls the Python object's method of the same name (docs/engines.md, "An engine in
// Python"). Its worlds never step concurrently (EngineDescription::concurrent is false).
#pragma once

#include <pybind11/pybind11.h>

#include "locotest/core/character_model.h"
#include "locotest/engine/registry.h"

namespace locotest {

/// The character as a Python engine receives it: plain dicts, lists and floats (docs/engines.md).
pybind11::dict model_to_dict(const CharacterModel& m);

/// Terrain as a Python engine's set_terrain receives it: {"ground_height": float, "boxes": [{"center", "orientation"
/// (w, x, y, z), "size"}], "planes": [{"normal", "point"}]}, lists of floats, world frame.
pybind11::dict terrain_to_dict(const Terrain& t);

/// A registry entry whose factory calls `factory(options: dict)` and wraps the Python object it returns.
/// `options` are declared like a C++ engine's (checked the same way before the factory sees them).
EngineDescription describe_python_engine(const std::string& name, pybind11::object factory,
                                         std::vector<OptionSpec> options, const std::string& library,
                                         const std::string& solver);

}  // namespace locotest
