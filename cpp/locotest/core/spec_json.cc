#include "locotest/core/spec_json.h"

#include <cstdio>
#include <vector>

namespace locotest {

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

namespace {

// the length of the well-formed UTF-8 sequence at s[i], or 0 if it is not one (RFC 3629: no overlongs, no
// surrogates, nothing past U+10FFFF)
size_t utf8_sequence(const std::string& s, size_t i) {
  const auto at = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = at(i);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned char lo = 0x80, hi = 0xbf;
  if (c >= 0xc2 && c <= 0xdf) n = 2;
  else if (c >= 0xe0 && c <= 0xef) {
    n = 3;
    if (c == 0xe0) lo = 0xa0;
    if (c == 0xed) hi = 0x9f;
  } else if (c >= 0xf0 && c <= 0xf4) {
    n = 4;
    if (c == 0xf0) lo = 0x90;
    if (c == 0xf4) hi = 0x8f;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (at(i + 1) < lo || at(i + 1) > hi) return 0;
  for (size_t k = 2; k < n; ++k)
    if (at(i + k) < 0x80 || at(i + k) > 0xbf) return 0;
  return n;
}

}  // namespace

std::string utf8_safe(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_sequence(s, i);
    if (n == 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(s[i]));
      out += buf;
      ++i;
    } else {
      out.append(s, i, n);
      i += n;
    }
  }
  return out;
}

std::string utf8_prefix(const std::string& s, size_t max_bytes) {
  if (s.size() <= max_bytes) return s;
  size_t n = max_bytes;
  // back off to the start of a character
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xc0) == 0x80) --n;
  return s.substr(0, n);
}

namespace {

size_t first_bad_utf8(const std::string& s) {
  for (size_t i = 0; i < s.size();) {
    const size_t n = utf8_sequence(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string::npos;
}

std::string line_column(const std::string& text, size_t offset) {
  size_t line = 1, col = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

// builds the document as nlohmann's own DOM parser would, and on the way: knows the field path of every value
// (so that a syntax error names its field), rejects nesting deeper than kMaxJsonDepth before anything recursive
// runs on it, and rejects a field given twice (which the DOM parser would silently let the last one win)
class SpecSax : public nlohmann::json_sax<nlohmann::json> {
 public:
  SpecSax(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  nlohmann::json root;
  std::string error;  // set when parsing stopped: the whole message

  bool null() override { return put(nullptr); }
  bool boolean(bool v) override { return put(v); }
  bool number_integer(number_integer_t v) override { return put(v); }
  bool number_unsigned(number_unsigned_t v) override { return put(v); }
  bool number_float(number_float_t v, const string_t&) override { return put(v); }
  bool string(string_t& v) override { return put(std::move(v)); }
  bool binary(binary_t& v) override { return put(nlohmann::json::binary(std::move(v))); }
  bool start_object(std::size_t) override { return open(nlohmann::json::object(), true); }
  bool start_array(std::size_t) override { return open(nlohmann::json::array(), false); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    Frame& f = frames_.back();
    if (f.node->contains(k)) {
      f.key = k;
      f.have_key = true;
      return stop("field given twice");
    }
    f.key = std::move(k);
    f.have_key = true;
    return true;
  }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::json::exception& ex) override {
    const std::string what = ex.what();
    if (ex.id == 406) {
      // nlohmann reads 1e999 as infinity and stops: out of double's range
      return stop("number out of range: " + utf8_prefix(utf8_safe(last_token), 40) + " (expected a finite number)");
    }
    if (what.find("UTF-8") != std::string::npos) {
      const size_t bad = first_bad_utf8(text_);
      if (bad != std::string::npos) {
        char byte[8];
        std::snprintf(byte, sizeof byte, "0x%02x", static_cast<unsigned char>(text_[bad]));
        return stop(std::string("not valid UTF-8 text: byte ") + byte + " at " + line_column(text_, bad) +
                    " (byte offset " + std::to_string(bad) + ")");
      }
    }
    // nlohmann's message already says the line and column; its last token may hold any bytes
    std::string m = what;
    const size_t tag = m.find("] ");
    if (m.rfind("[json.exception.", 0) == 0 && tag != std::string::npos) m = m.substr(tag + 2);
    (void)position;
    return stop("not valid JSON: " + utf8_prefix(utf8_safe(m), 300));
  }

 private:
  struct Frame {
    nlohmann::json* node;
    bool is_object;
    std::string key;
    bool have_key = false;
  };

  nlohmann::json* slot() {
    if (frames_.empty()) return &root;
    Frame& f = frames_.back();
    if (f.is_object) return &(*f.node)[f.key];
    f.node->push_back(nullptr);
    return &f.node->back();
  }
  // a value is done: the object it is in waits for its next field name
  void value_done() {
    if (!frames_.empty() && frames_.back().is_object) frames_.back().have_key = false;
  }
  bool put(nlohmann::json v) {
    *slot() = std::move(v);
    value_done();
    return true;
  }
  bool open(nlohmann::json v, bool is_object) {
    if (frames_.size() >= kMaxJsonDepth)
      return stop("nested deeper than " + std::to_string(kMaxJsonDepth) + " levels of arrays and objects");
    nlohmann::json* s = slot();
    *s = std::move(v);
    frames_.push_back(Frame{s, is_object, {}, false});
    return true;
  }
  bool close() {
    frames_.pop_back();
    value_done();
    return true;
  }
  // the field path of where the parser stands now, as SpecNode writes paths
  std::string path() const {
    std::string p;
    for (size_t k = 0; k < frames_.size(); ++k) {
      const Frame& f = frames_[k];
      if (f.is_object) {
        if (!f.have_key) return (p.empty() ? "(top level)" : p) + " (a field name)";
        p += (p.empty() ? "" : ".") + utf8_safe(f.key);
      } else {
        // an array below the innermost holds the open element last; the innermost is reading its next one
        const size_t n = f.node->size();
        p += "[" + std::to_string(k + 1 < frames_.size() ? n - 1 : n) + "]";
      }
    }
    return p.empty() ? "(top level)" : p;
  }
  bool stop(const std::string& what) {
    // the path is shortened: a nesting error can stand 32 levels deep
    error = source_ + ": " + utf8_prefix(path(), 400) + ": " + what;
    return false;
  }

  const std::string& text_;
  const std::string source_;
  std::vector<Frame> frames_;
};

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  if (text.size() > kMaxFileBytes)
    throw std::invalid_argument(utf8_safe(source) + ": " + std::to_string(text.size()) + " bytes; a file holds at most " +
                                std::to_string(kMaxFileBytes));
  SpecSax sax(text, utf8_safe(source));
  bool ok = false;
  try {
    ok = nlohmann::json::sax_parse(text, &sax);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(utf8_safe(source) + ": not valid JSON: " + utf8_prefix(utf8_safe(e.what()), 300));
  }
  if (!ok) throw std::invalid_argument(sax.error.empty() ? utf8_safe(source) + ": not valid JSON" : sax.error);
  return std::move(sax.root);
}

}  // namespace locotest
