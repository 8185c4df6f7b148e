#include "locotest/engine/options.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace locotest {
namespace {

std::string list_text(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

std::string number_text(double x) {
  // the shortest text that reads back as x, written out in full (1000, not 1e+03) where that is short
  std::string first;
  for (int p = 1; p <= 17; ++p) {
    char b[40];
    std::snprintf(b, sizeof b, "%.*g", p, x);
    if (std::strtod(b, nullptr) != x) continue;
    const std::string t = b;
    if (first.empty()) first = t;
    const double a = std::fabs(x);
    if (t.find('e') == std::string::npos || a >= 1e6 || a < 1e-4) return t;
  }
  return first.empty() ? std::to_string(x) : first;
}

std::string Bounds::describe(bool integer) const {
  const std::string what = integer ? "an integer" : "a finite number";
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return what + " in " + (lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
  if (has_lo) return what + (lo_open ? " > " : " >= ") + number_text(lo);
  if (has_hi) return what + (hi_open ? " < " : " <= ") + number_text(hi);
  return what;
}

std::string OptionSpec::accepts() const {
  switch (type) {
    case OptionType::kNumber: return bounds.describe(false);
    case OptionType::kInteger: return bounds.describe(true);
    case OptionType::kFlag: return "True or False";
    case OptionType::kWord: return "one of: " + list_text(choices);
  }
  return "";
}

std::string option_value_text(const OptionValue& v) {
  if (auto d = std::get_if<double>(&v)) return number_text(*d);
  if (auto l = std::get_if<long>(&v)) return std::to_string(*l);
  if (auto b = std::get_if<bool>(&v)) return *b ? "True" : "False";
  return "'" + std::get<std::string>(v) + "'";
}

OptionValue checked_option_value(const std::string& engine, const OptionSpec& spec, const OptionValue& v) {
  auto fail = [&]() -> OptionValue {
    throw std::invalid_argument("option '" + spec.name + "' of engine '" + engine + "' got " + option_value_text(v) +
                                "; expected " + spec.accepts());
  };
  switch (spec.type) {
    case OptionType::kNumber: {
      double x;
      if (auto d = std::get_if<double>(&v)) x = *d;
      else if (auto l = std::get_if<long>(&v)) x = double(*l);
      else return fail();
      return spec.bounds.contains(x) ? OptionValue(x) : fail();
    }
    case OptionType::kInteger: {
      auto l = std::get_if<long>(&v);
      if (!l || !spec.bounds.contains(double(*l))) return fail();
      return *l;
    }
    case OptionType::kFlag:
      return std::holds_alternative<bool>(v) ? v : fail();
    case OptionType::kWord: {
      auto w = std::get_if<std::string>(&v);
      if (!w || std::find(spec.choices.begin(), spec.choices.end(), *w) == spec.choices.end()) return fail();
      return v;
    }
  }
  return fail();
}

void check_option_names(const std::string& engine, const OptionMap& given, const std::vector<OptionSpec>& specs) {
  for (const auto& kv : given) {
    const bool known = std::any_of(specs.begin(), specs.end(), [&](const OptionSpec& s) { return s.name == kv.first; });
    if (known) continue;
    std::vector<std::string> names;
    for (const auto& s : specs) names.push_back(s.name);
    std::sort(names.begin(), names.end());
    throw std::invalid_argument("unknown option '" + kv.first + "' for engine '" + engine + "'; accepted: " +
                                (names.empty() ? std::string("none") : list_text(names)));
  }
}

}  // namespace locotest
