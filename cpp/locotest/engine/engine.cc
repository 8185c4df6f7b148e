#include "locotest/engine/engine.h"

#include <algorithm>

namespace locotest {

std::vector<std::string> EngineRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& kv : factories_) out.push_back(kv.first);
  return out;
}

std::unique_ptr<Engine> EngineRegistry::create(const std::string& name, const OptionMap& options) const {
  auto it = factories_.find(name);
  if (it == factories_.end()) {
    std::string list;
    for (const auto& n : names()) list += (list.empty() ? "" : ", ") + n;
    std::string missing;
    for (const auto& n : engines_not_built()) missing += (missing.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown engine '" + name + "'; available: " + list +
                                (missing.empty() ? "" : "; not built: " + missing));
  }
  return it->second(options);
}

const EngineRegistry& EngineRegistry::builtin() {
  static const EngineRegistry r = [] {
    EngineRegistry reg;
    register_builtin_engines(reg);
    return reg;
  }();
  return r;
}

double option_number(const OptionMap& o, const std::string& key, double fallback) {
  auto it = o.find(key);
  if (it == o.end()) return fallback;
  if (auto d = std::get_if<double>(&it->second)) return *d;
  if (auto l = std::get_if<long>(&it->second)) return double(*l);
  throw std::invalid_argument("option '" + key + "' expects a number");
}

long option_integer(const OptionMap& o, const std::string& key, long fallback) {
  auto it = o.find(key);
  if (it == o.end()) return fallback;
  if (auto l = std::get_if<long>(&it->second)) return *l;
  throw std::invalid_argument("option '" + key + "' expects an integer");
}

bool option_flag(const OptionMap& o, const std::string& key, bool fallback) {
  auto it = o.find(key);
  if (it == o.end()) return fallback;
  if (auto b = std::get_if<bool>(&it->second)) return *b;
  throw std::invalid_argument("option '" + key + "' expects a bool");
}

std::string option_word(const OptionMap& o, const std::string& key, const std::string& fallback,
                        const std::vector<std::string>& allowed) {
  auto it = o.find(key);
  if (it == o.end()) return fallback;
  const std::string* w = std::get_if<std::string>(&it->second);
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  if (!w) throw std::invalid_argument("option '" + key + "' expects one of: " + list);
  if (std::find(allowed.begin(), allowed.end(), *w) == allowed.end())
    throw std::invalid_argument("option '" + key + "' got '" + *w + "'; expected one of: " + list);
  return *w;
}

void check_option_names(const std::string& engine, const OptionMap& o, const OptionMap& defaults) {
  for (const auto& kv : o)
    if (defaults.count(kv.first) == 0) {
      std::string list;
      for (const auto& k : defaults) list += (list.empty() ? "" : ", ") + k.first;
      throw std::invalid_argument("unknown option '" + kv.first + "' for engine '" + engine +
                                  "'; accepted: " + list);
    }
}

}  // namespace locotest
