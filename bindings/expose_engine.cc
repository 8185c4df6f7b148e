// The engine registry: names, declared options, build information, and engines registered at run time
// (C++ plugins and engines written in Python).
#include <cmath>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "expose.h"
#include "options_convert.h"
#include "python_engine.h"
#include "locotest/engine/registry.h"

namespace py = pybind11;

namespace locotest {
namespace {

const char* type_name(OptionType t) {
  switch (t) {
    case OptionType::kNumber: return "number";
    case OptionType::kInteger: return "integer";
    case OptionType::kFlag: return "flag";
    case OptionType::kWord: return "word";
  }
  return "?";
}

py::list option_specs(const std::vector<OptionSpec>& specs) {
  py::list out;
  for (const auto& s : specs) {
    py::dict d;
    d["name"] = s.name;
    d["type"] = type_name(s.type);
    d["default"] = bindings::option_to_py(s.default_value);
    const bool numeric = s.type == OptionType::kNumber || s.type == OptionType::kInteger;
    d["min"] = numeric && std::isfinite(s.bounds.lo) ? py::object(py::float_(s.bounds.lo)) : py::object(py::none());
    d["max"] = numeric && std::isfinite(s.bounds.hi) ? py::object(py::float_(s.bounds.hi)) : py::object(py::none());
    d["min_open"] = s.bounds.lo_open;
    d["max_open"] = s.bounds.hi_open;
    d["choices"] = s.choices;
    d["accepts"] = s.accepts();
    d["doc"] = s.doc;
    out.append(d);
  }
  return out;
}

OptionSpec spec_from_dict(const py::dict& d) {
  OptionSpec s;
  auto need = [&](const char* k) {
    if (!d.contains(k)) throw std::invalid_argument(std::string("an option declaration needs '") + k + "'");
    return d[k];
  };
  s.name = py::str(need("name"));
  const std::string type = py::str(need("type"));
  py::object def = need("default");
  if (type == "number") {
    s.type = OptionType::kNumber;
    s.default_value = def.cast<double>();
  } else if (type == "integer") {
    s.type = OptionType::kInteger;
    s.default_value = def.cast<long>();
  } else if (type == "flag") {
    s.type = OptionType::kFlag;
    s.default_value = def.cast<bool>();
  } else if (type == "word") {
    s.type = OptionType::kWord;
    s.default_value = def.cast<std::string>();
    s.choices = need("choices").cast<std::vector<std::string>>();
  } else {
    throw std::invalid_argument("option '" + s.name + "': type '" + type + "' is not one of number, integer, flag, word");
  }
  if (d.contains("min") && !d["min"].is_none()) s.bounds.lo = d["min"].cast<double>();
  if (d.contains("max") && !d["max"].is_none()) s.bounds.hi = d["max"].cast<double>();
  if (d.contains("min_open")) s.bounds.lo_open = d["min_open"].cast<bool>();
  if (d.contains("max_open")) s.bounds.hi_open = d["max_open"].cast<bool>();
  if (d.contains("doc")) s.doc = py::str(d["doc"]);
  checked_option_value("(declaration)", s, s.default_value);
  return s;
}

py::dict describe(const EngineDescription& e) {
  py::dict d;
  d["name"] = e.name;
  d["library"] = e.library;
  d["solver"] = e.solver;
  d["origin"] = e.origin;
  d["concurrent"] = e.concurrent;
  d["profile_entry_points"] = e.profile_entry_points;
  py::dict details;
  if (e.details)
    for (const auto& kv : e.details()) details[py::str(kv.first)] = kv.second;
  d["details"] = details;
  return d;
}

}  // namespace

void expose_engine(py::module_& m) {
  register_builtin_engines(EngineRegistry::global());

  m.def("engines", [] { return EngineRegistry::global().names(); },
        "Engine names this process can create (built in and registered), e.g. ['ode', 'ode-quick'].");
  m.def("engines_not_built", [] { return EngineRegistry::global().not_built(); },
        "Engines this source knows but this build left out, with why.");
  m.def("engine_options", [](const std::string& name) { return option_specs(EngineRegistry::global().find(name)->options); },
        py::arg("engine"),
        "The options an engine declares: a list of dicts with name, type ('number', 'integer', 'flag', 'word'), "
        "default, min, max (None when unbounded), min_open, max_open, choices, accepts (in words) and doc.");
  m.def("engine_info", [](const std::string& name) { return describe(*EngineRegistry::global().find(name)); },
        py::arg("engine"),
        "What the registry knows of an engine: library (with version), solver, origin ('built in', "
        "'plugin <path>', 'python'), concurrent, profile_entry_points and run-time details.");
  m.def("build_info", [] {
    py::dict d;
    d["version"] = LOCOTEST_VERSION;
    d["source_hash"] = LOCOTEST_SOURCE_HASH;
    d["build_type"] = LOCOTEST_BUILD_TYPE;
    d["cxx_flags"] = LOCOTEST_CXX_FLAGS;
    d["compiler"] = __VERSION__;
    py::dict libraries;
    for (const auto& name : EngineRegistry::global().names())
      libraries[py::str(name)] = EngineRegistry::global().find(name)->library;
    d["libraries"] = libraries;
    d["engines"] = EngineRegistry::global().names();
    return d;
  }, "Version, source hash, compile flags, and each engine's library and version, as a dict.");

  m.def("register_python_engine",
        [](const std::string& name, py::object factory, const std::vector<py::dict>& options,
           const std::string& library, const std::string& solver, bool replace) {
          if (!PyCallable_Check(factory.ptr())) throw std::invalid_argument("register_engine: factory must be callable");
          std::vector<OptionSpec> specs;
          for (const auto& d : options) specs.push_back(spec_from_dict(d));
          EngineRegistry::global().add(describe_python_engine(name, std::move(factory), std::move(specs), library, solver),
                                       replace);
        },
        py::arg("name"), py::arg("factory"), py::arg("options"), py::arg("library"), py::arg("solver"),
        py::arg("replace"), "Registers an engine written in Python (see locotest.register_engine).");
  m.def("unregister_engine", [](const std::string& name) { return EngineRegistry::global().remove(name); },
        py::arg("name"), "Removes an engine registered at run time; returns whether one was removed.");
  m.def("load_engine_plugin", &load_engine_plugin, py::arg("path"),
        "Loads a C++ engine plugin (a shared library) and registers its engines; returns their names.");
  m.def("character_model", [](const std::string& path) { return model_to_dict(load_character(path)); },
        py::arg("path"), "A character file as the dict a Python engine's add_character receives.");
}

}  // namespace locotest
