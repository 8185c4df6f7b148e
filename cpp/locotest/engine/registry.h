// Engines by name: the built-in adapters, C++ plugins loaded from shared libraries, and engines written in
// Python, all behind the one Engine interface. Registration is explicit, never by static initialisers.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "locotest/engine/engine.h"

namespace locotest {

/// Everything the registry knows of an engine before any world of it exists.
struct EngineDescription {
  std::string name;     ///< registry key, e.g. "ode-quick"
  std::string library;  ///< e.g. "ODE 0.16.2"
  std::string solver;   ///< e.g. "dWorldQuickStep (PGS)"
  std::vector<OptionSpec> options;
  EngineFactory create;
  /// false: the engine's worlds must not step on several threads at once (e.g. an engine written in Python,
  /// whose calls take the GIL); a World then steps them one at a time on the calling thread.
  bool concurrent = true;
  std::string origin = "built in";  ///< "built in", "plugin <path>" or "python"
  /// Functions (as callgrind names them) under which the engine's own step work runs: the benchmark counts
  /// the instructions below them as the engine's, the rest as the controller's and the World's.
  std::vector<std::string> profile_entry_points;
  /// Run-time facts worth printing with a result (e.g. how ode-quick draws its random numbers).
  std::function<std::map<std::string, std::string>()> details;
};

class EngineRegistry {
 public:
  /// The registry of this process. The layer that links the adapters fills it (the Python module calls
  /// register_builtin_engines when it loads); the World only looks names up.
  static EngineRegistry& global();

  /// @throws std::invalid_argument for an empty name, a name already taken (unless `replace`) or no factory
  void add(EngineDescription d, bool replace = false);
  /// Removes an engine registered at run time; built-in engines stay. @returns whether one was removed
  bool remove(const std::string& name);
  bool has(const std::string& name) const;
  std::vector<std::string> names() const;
  /// @throws std::invalid_argument for an unknown name, listing the available ones and those not built
  std::shared_ptr<const EngineDescription> find(const std::string& name) const;
  /// Engines the registering layer knows of but could not register, with why ("bullet (configured with ...)").
  void add_not_built(const std::string& what);
  std::vector<std::string> not_built() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const EngineDescription>> engines_;
  std::vector<std::string> not_built_;
};

/// The interface a C++ engine plugin registers through (a shared library built against these headers with
/// the same compiler). The plugin exports
///   extern "C" int locotest_engine_plugin_abi();                       // returns kEnginePluginAbi
///   extern "C" void locotest_engine_plugin_register(locotest::EnginePluginHost* host);
/// and calls host->add() once per engine it provides.
/// ABI 2 added Engine::set_terrain (terrain beside the ground plane).
constexpr int kEnginePluginAbi = 2;
#define LOCOTEST_PLUGIN_EXPORT __attribute__((visibility("default")))
class EnginePluginHost {
 public:
  virtual ~EnginePluginHost() = default;
  virtual void add(EngineDescription d) = 0;
};

/// Loads a plugin and registers its engines. @returns their names
/// @throws std::invalid_argument when the file cannot be loaded, lacks the entry points or has another ABI
std::vector<std::string> load_engine_plugin(const std::string& path);

/// Registers the adapters compiled into this build, and notes those this build left out (add_not_built); its
/// definition is generated from the engines' folders (cmake/builtin_engines.cc.in).
void register_builtin_engines(EngineRegistry& r);

}  // namespace locotest
