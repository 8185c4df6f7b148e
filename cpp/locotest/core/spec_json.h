// Reading our data files: typed field access whose errors name the file, the field path and what was expected.
#pragma once

#include <nlohmann/json.hpp>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>

#include "locotest/core/math.h"

namespace locotest {

/// Limits every data file is held to, before any engine sees it (docs/character_format.md#limits).
inline constexpr size_t kMaxJsonDepth = 32;            ///< arrays and objects nested in each other
inline constexpr size_t kMaxFileBytes = 16u << 20;     ///< 16 MiB

/// A number as messages print it: up to 12 significant digits (1e-16 stays 1e-16, not 0.000000).
std::string format_number(double v);
/// The text with every byte that is not part of well-formed UTF-8 written as \xNN (Python can show it).
std::string utf8_safe(const std::string& s);
/// At most max_bytes of s, never cut inside a UTF-8 character.
std::string utf8_prefix(const std::string& s, size_t max_bytes);

/// A JSON value together with where it came from (file and field path), for precise error messages.
class SpecNode {
 public:
  SpecNode(const nlohmann::json& j, std::string file, std::string path)
      : j_(&j), file_(std::move(file)), path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(utf8_safe(file_ + ": " + (path_.empty() ? "(top level)" : path_) + ": " + what));
  }
  const nlohmann::json& json() const { return *j_; }
  const std::string& path() const { return path_; }
  bool has(const std::string& key) const { return j_->is_object() && j_->contains(key); }

  SpecNode operator[](const std::string& key) const {
    if (!j_->is_object()) fail("expected an object, got " + type_name());
    auto it = j_->find(key);
    if (it == j_->end()) child_path_fail(key, "missing required field");
    return SpecNode(*it, file_, join(key));
  }
  SpecNode operator[](size_t i) const {
    if (!j_->is_array()) fail("expected an array, got " + type_name());
    if (i >= j_->size()) fail("expected an entry [" + std::to_string(i) + "], the array has " + std::to_string(j_->size()));
    return SpecNode((*j_)[i], file_, path_ + "[" + std::to_string(i) + "]");
  }

  size_t array_size() const {
    if (!j_->is_array()) fail("expected an array, got " + type_name());
    return j_->size();
  }
  /// The size of an array that may hold at most `max` entries (`what` names them in the message).
  size_t array_size(size_t max, const char* what) const {
    const size_t n = array_size();
    if (n > max)
      fail("expected at most " + std::to_string(max) + " " + what + ", got " + std::to_string(n));
    return n;
  }
  std::string str() const {
    if (!j_->is_string()) fail("expected a string, got " + type_name());
    return j_->get<std::string>();
  }
  bool boolean() const {
    if (!j_->is_boolean()) fail("expected true or false, got " + type_name());
    return j_->get<bool>();
  }
  double number() const {
    if (!j_->is_number()) fail("expected a number, got " + type_name());
    const double v = j_->get<double>();
    if (!std::isfinite(v)) fail("expected a finite number");
    return v;
  }
  double positive() const {
    const double v = number();
    if (!(v > 0)) fail("expected a positive number, got " + format_number(v));
    return v;
  }
  double non_negative() const {
    const double v = number();
    if (!(v >= 0)) fail("expected a number >= 0, got " + format_number(v));
    return v;
  }
  /// A number in [lo, hi]; `what` says what it is ("a mass (kg)").
  double number_in(double lo, double hi, const char* what = "a number") const {
    const double v = number();
    check_in(v, lo, hi, what);
    return v;
  }
  /// Fails unless lo <= v <= hi.
  void check_in(double v, double lo, double hi, const char* what = "a number") const {
    if (!(v >= lo && v <= hi))
      fail(std::string("expected ") + what + " in [" + format_number(lo) + ", " + format_number(hi) + "], got " +
           format_number(v));
  }
  /// Three numbers, each of magnitude at most `bound`.
  Vec3 vec3_within(double bound, const char* what = "a coordinate") const {
    const Vec3 v = vec3();
    for (int i = 0; i < 3; ++i) (*this)[size_t(i)].check_in(v[i], -bound, bound, what);
    return v;
  }
  Vec3 vec3() const {
    if (!j_->is_array() || j_->size() != 3) fail("expected an array of 3 numbers, got " + brief());
    return Vec3((*this)[0].number(), (*this)[1].number(), (*this)[2].number());
  }
  /// A unit vector, normalised if within 1e-6 of unit length: every engine then gets the same exact axis.
  Vec3 unit_vec3() const {
    const Vec3 v = vec3();
    if (std::abs(v.norm() - 1.0) > 1e-6) fail("expected a unit vector, got length " + format_number(v.norm()));
    // an exact unit axis stays bit for bit as written
    return v.norm() == 1.0 ? v : Vec3(v / v.norm());
  }
  /// A quaternion written (w, x, y, z); normalised if within 1e-4 of unit length.
  Quat quat_wxyz() const {
    if (!j_->is_array() || j_->size() != 4) fail("expected a quaternion [w, x, y, z], got " + brief());
    Quat q((*this)[0].number(), (*this)[1].number(), (*this)[2].number(), (*this)[3].number());
    if (std::abs(q.norm() - 1.0) > 1e-4) fail("expected a unit quaternion, got norm " + format_number(q.norm()));
    q.normalize();
    return q;
  }
  /// [lo, hi] with lo <= hi.
  std::pair<double, double> range() const {
    if (!j_->is_array() || j_->size() != 2) fail("expected [low, high], got " + brief());
    const double lo = (*this)[0].number(), hi = (*this)[1].number();
    if (lo > hi) fail("expected low <= high, got [" + format_number(lo) + ", " + format_number(hi) + "]");
    return {lo, hi};
  }
  /// Fails on any key outside `allowed` (catches typos that would otherwise be silently ignored).
  void only_keys(const std::set<std::string>& allowed) const {
    if (!j_->is_object()) fail("expected an object, got " + type_name());
    for (auto it = j_->begin(); it != j_->end(); ++it)
      if (!allowed.count(it.key())) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        child_path_fail(it.key(), "unknown field; expected one of: " + list);
      }
  }

 private:
  std::string join(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] void child_path_fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(utf8_safe(file_ + ": " + join(key) + ": " + what));
  }
  std::string type_name() const { return j_->type_name(); }
  std::string brief() const {
    std::string s = j_->dump();
    return s.size() > 60 ? utf8_prefix(s, 57) + "..." : s;
  }

  const nlohmann::json* j_;
  std::string file_;
  std::string path_;
};

/// Parses JSON text: a syntax error, a number out of double's range (1e999), text that is not UTF-8, a field given
/// twice or nesting deeper than kMaxJsonDepth each throw std::invalid_argument naming the source and the field path;
/// so does a text longer than kMaxFileBytes.
nlohmann::json parse_json_text(const std::string& text, const std::string& source);

/// FNV-1a of a text: the fingerprint of what a model or style was parsed from (World shares what it
/// compiles from the same texts).
inline uint64_t text_fingerprint(const std::string& text) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h | 1;  // never 0, which means "built in code"
}

/// Reads a whole file; a missing file, or one longer than kMaxFileBytes, is an invalid_argument naming it.
std::string read_text_file(const std::string& path);

}  // namespace locotest
