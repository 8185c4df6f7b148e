#include "locotest/engine/registry.h"

#include <dlfcn.h>

#include <stdexcept>

namespace locotest {
namespace {

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

EngineRegistry& EngineRegistry::global() {
  static EngineRegistry* r = new EngineRegistry;  // never destroyed: its factories may live in plugins
  return *r;
}

void EngineRegistry::add(EngineDescription d, bool replace) {
  if (d.name.empty()) throw std::invalid_argument("an engine needs a non-empty name");
  if (!d.create) throw std::invalid_argument("engine '" + d.name + "' has no factory");
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = engines_.find(d.name);
  if (it != engines_.end()) {
    if (!replace)
      throw std::invalid_argument("engine '" + d.name + "' is already registered (" + it->second->origin +
                                  "); pass replace=True to replace it");
    if (it->second->origin == "built in")
      throw std::invalid_argument("engine '" + d.name + "' is built in and cannot be replaced");
  }
  const std::string name = d.name;
  engines_[name] = std::make_shared<const EngineDescription>(std::move(d));
}

bool EngineRegistry::remove(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = engines_.find(name);
  if (it == engines_.end() || it->second->origin == "built in") return false;
  engines_.erase(it);
  return true;
}

bool EngineRegistry::has(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return engines_.count(name) > 0;
}

std::vector<std::string> EngineRegistry::names() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  for (const auto& kv : engines_) out.push_back(kv.first);
  return out;
}

std::shared_ptr<const EngineDescription> EngineRegistry::find(const std::string& name) const {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = engines_.find(name);
    if (it != engines_.end()) return it->second;
  }
  const std::string missing = joined(not_built());
  throw std::invalid_argument("unknown engine '" + name + "'; available: " + joined(names()) +
                              (missing.empty() ? "" : "; not built: " + missing));
}

void EngineRegistry::add_not_built(const std::string& what) {
  std::lock_guard<std::mutex> lock(mutex_);
  not_built_.push_back(what);
}

std::vector<std::string> EngineRegistry::not_built() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return not_built_;
}

std::vector<std::string> load_engine_plugin(const std::string& path) {
  // RTLD_LOCAL: a plugin's symbols (its own copy of the core, its engine) stay out of the process scope
  void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) throw std::invalid_argument("cannot load engine plugin '" + path + "': " + dlerror());
  auto abi = reinterpret_cast<int (*)()>(dlsym(lib, "locotest_engine_plugin_abi"));
  auto reg = reinterpret_cast<void (*)(EnginePluginHost*)>(dlsym(lib, "locotest_engine_plugin_register"));
  if (!abi || !reg) {
    dlclose(lib);
    throw std::invalid_argument("'" + path + "' is not a locotest engine plugin: it lacks "
                                "locotest_engine_plugin_abi / locotest_engine_plugin_register");
  }
  if (abi() != kEnginePluginAbi) {
    const int got = abi();
    dlclose(lib);
    throw std::invalid_argument("engine plugin '" + path + "' was built for plugin ABI " + std::to_string(got) +
                                "; this locotest has ABI " + std::to_string(kEnginePluginAbi) + ": rebuild it");
  }
  struct Host : EnginePluginHost {
    std::string path;
    std::vector<EngineDescription> got;
    void add(EngineDescription d) override { got.push_back(std::move(d)); }
  } host;
  host.path = path;
  reg(&host);
  if (host.got.empty()) throw std::invalid_argument("engine plugin '" + path + "' registered no engine");
  std::vector<std::string> names;
  for (auto& d : host.got) {
    d.origin = "plugin " + path;
    names.push_back(d.name);
    EngineRegistry::global().add(std::move(d));
  }
  // the library stays loaded: the registered factories and every engine they make live in it
  return names;
}

}  // namespace locotest
