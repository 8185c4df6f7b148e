// Engine options, each declared once: name, type, default, range and a one-line doc. One declaration drives
// parsing, validation, the options an engine reports, the error messages and the docs/engines.md tables.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace locotest {

/// The shortest text that reads back as x, written out in full (1000, not 1e+03) where that is short: how
/// every error message of the core writes a number.
std::string number_text(double x);

/// An engine option value: a number, an integer, a flag or a word.
using OptionValue = std::variant<double, long, bool, std::string>;
using OptionMap = std::map<std::string, OptionValue>;

enum class OptionType { kNumber, kInteger, kFlag, kWord };

/// The values a number or integer option accepts: lo..hi, each end open or closed; always finite.
struct Bounds {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;

  static Bounds any() { return {}; }
  static Bounds at_least(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
  static Bounds above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true, false}; }
  static Bounds at_most(double hi) { return {-std::numeric_limits<double>::infinity(), hi, false, false}; }
  static Bounds closed(double lo, double hi) { return {lo, hi, false, false}; }
  /// (lo, hi]
  static Bounds open_closed(double lo, double hi) { return {lo, hi, true, false}; }
  /// [lo, hi)
  static Bounds closed_open(double lo, double hi) { return {lo, hi, false, true}; }

  bool contains(double x) const {
    if (!std::isfinite(x)) return false;
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
  }
  /// e.g. "a finite number in (0, 1]", "an integer in [1, 64]", "a finite number >= 0"
  std::string describe(bool integer) const;
};

/// One option as users see it; `choices` only for words.
struct OptionSpec {
  std::string name;
  OptionType type = OptionType::kNumber;
  OptionValue default_value;
  Bounds bounds;
  std::vector<std::string> choices;
  std::string doc;

  /// What the option accepts, in words (the error messages and the docs use it).
  std::string accepts() const;
};

/// Checks a value given for `spec` and converts it to the option's type (an integer is accepted for a
/// number). @throws std::invalid_argument naming the engine, the option, the value and what is accepted.
OptionValue checked_option_value(const std::string& engine, const OptionSpec& spec, const OptionValue& v);
/// Fails on a name that no spec has, listing the accepted ones.
void check_option_names(const std::string& engine, const OptionMap& given, const std::vector<OptionSpec>& specs);
std::string option_value_text(const OptionValue& v);

/// The options of one engine, bound to the fields of its settings struct S: declare each option once here,
/// then parse() fills an S from what the user gave (defaults for the rest) and values() reports an S.
template <class S>
class OptionTable {
 public:
  OptionTable& number(const char* name, double S::*field, double def, Bounds b, const char* doc) {
    add({name, OptionType::kNumber, def, b, {}, doc},
        [field](S& s, const OptionValue& v) { s.*field = std::get<double>(v); },
        [field](const S& s) { return OptionValue(s.*field); });
    return *this;
  }
  OptionTable& integer(const char* name, long S::*field, long def, Bounds b, const char* doc) {
    add({name, OptionType::kInteger, def, b, {}, doc},
        [field](S& s, const OptionValue& v) { s.*field = std::get<long>(v); },
        [field](const S& s) { return OptionValue(s.*field); });
    return *this;
  }
  OptionTable& integer(const char* name, int S::*field, int def, Bounds b, const char* doc) {
    add({name, OptionType::kInteger, long(def), b, {}, doc},
        [field](S& s, const OptionValue& v) { s.*field = int(std::get<long>(v)); },
        [field](const S& s) { return OptionValue(long(s.*field)); });
    return *this;
  }
  OptionTable& flag(const char* name, bool S::*field, bool def, const char* doc) {
    add({name, OptionType::kFlag, def, {}, {}, doc},
        [field](S& s, const OptionValue& v) { s.*field = std::get<bool>(v); },
        [field](const S& s) { return OptionValue(s.*field); });
    return *this;
  }
  OptionTable& word(const char* name, std::string S::*field, const char* def, std::vector<std::string> choices,
                    const char* doc) {
    add({name, OptionType::kWord, std::string(def), {}, std::move(choices), doc},
        [field](S& s, const OptionValue& v) { s.*field = std::get<std::string>(v); },
        [field](const S& s) { return OptionValue(s.*field); });
    return *this;
  }

  const std::vector<OptionSpec>& specs() const { return specs_; }

  /// The defaults overridden by `given`, every value checked.
  /// @throws std::invalid_argument for an unknown name, a wrong type or a value out of range
  S parse(const std::string& engine, const OptionMap& given) const {
    check_option_names(engine, given, specs_);
    S s{};
    for (size_t i = 0; i < specs_.size(); ++i) {
      auto it = given.find(specs_[i].name);
      set_[i](s, it == given.end() ? specs_[i].default_value : checked_option_value(engine, specs_[i], it->second));
    }
    return s;
  }

  OptionMap values(const S& s) const {
    OptionMap o;
    for (size_t i = 0; i < specs_.size(); ++i) o[specs_[i].name] = get_[i](s);
    return o;
  }

 private:
  void add(OptionSpec spec, std::function<void(S&, const OptionValue&)> set, std::function<OptionValue(const S&)> get) {
    for (const auto& s : specs_)
      if (s.name == spec.name) throw std::logic_error("option '" + spec.name + "' declared twice");
    checked_option_value("(declaration)", spec, spec.default_value);  // a default must be a value it accepts
    specs_.push_back(std::move(spec));
    set_.push_back(std::move(set));
    get_.push_back(std::move(get));
  }

  std::vector<OptionSpec> specs_;
  std::vector<std::function<void(S&, const OptionValue&)>> set_;
  std::vector<std::function<OptionValue(const S&)>> get_;
};

}  // namespace locotest
