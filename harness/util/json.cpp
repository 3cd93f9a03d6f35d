#include "harness/util/json.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {

namespace {

// What the library does not check, in one pass over the text before it parses: the nesting depth
// and keys repeated within an object, each named with its line. Syntax errors are left to the
// parser (the scan stops at an unterminated string).
void prescan_json(const std::string& text, const std::string& where) {
  struct Level {
    bool object;
    bool expect_key;
    std::set<std::string> keys;
  };
  std::vector<Level> stack;
  std::size_t line = 1;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
    } else if (c == '"') {
      const std::size_t start = i++;
      bool escaped = false;
      for (; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') {
          escaped = true;
          ++i;
        }
      if (i >= text.size()) return;
      if (!stack.empty() && stack.back().object && stack.back().expect_key) {
        std::string key = text.substr(start + 1, i - start - 1);
        if (escaped) {
          try {
            key = json::parse(text.substr(start, i - start + 1)).get<std::string>();
          } catch (const json::exception&) {
            return;  // a bad escape: the parser names it
          }
        }
        if (!stack.back().keys.insert(key).second)
          throw InputError(where + ":" + std::to_string(line),
                           "the key " + json(key).dump(-1, ' ', false, json::error_handler_t::replace) + " a second time in one object",
                           "each key once per object (a repeated key would silently replace the first value)");
        stack.back().expect_key = false;
      }
    } else if (c == '{' || c == '[') {
      if (stack.size() >= kJsonMaxDepth)
        throw InputError(where + ":" + std::to_string(line), fmt::format("arrays and objects nested deeper than {} levels", kJsonMaxDepth),
                         fmt::format("at most {} levels of nesting (the JSON depth limit)", kJsonMaxDepth));
      stack.push_back({c == '{', c == '{', {}});
    } else if (c == '}' || c == ']') {
      if (!stack.empty()) stack.pop_back();
    } else if (c == ',') {
      if (!stack.empty() && stack.back().object) stack.back().expect_key = true;
    }
  }
}

// Levenshtein distance, for near misses of known keys.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

json parse_json(const std::string& text, const std::string& where) {
  prescan_json(text, where);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    // Translate the byte offset into a line number for the message.
    std::size_t line = 1;
    for (std::size_t i = 0; i < e.byte && i < text.size(); ++i)
      if (text[i] == '\n') ++line;
    std::string what = e.what();
    auto p = what.find("parse error");
    throw InputError(where + ":" + std::to_string(line), "invalid JSON (" + (p == std::string::npos ? what : what.substr(p)) + ")",
                     "a JSON document");
  } catch (const json::exception& e) {
    // e.g. out_of_range 406 for a number that overflows a double (found by fuzzing).
    throw InputError(where, std::string("invalid JSON (") + e.what() + ")", "a JSON document");
  }
}

json load_json_file(const std::filesystem::path& path) { return parse_json(read_text_file(path, kJsonMaxBytes), path.string()); }

std::string describe(const json& v) {
  std::string s;
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return std::string("boolean ") + (v.get<bool>() ? "true" : "false");
    case json::value_t::string: s = v.get<std::string>(); return "string \"" + (s.size() > 40 ? s.substr(0, 40) + "..." : s) + "\"";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "number " + v.dump();
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    default: return "a " + std::string(v.type_name());
  }
}

std::string JsonView::where() const { return path_.empty() ? file_ : file_ + ": " + path_; }
std::string JsonView::where(const std::string& key) const {
  return file_ + ": " + (path_.empty() ? key : path_ + "." + key);
}

void JsonView::fail(const std::string& expected) const { throw InputError(where(), describe(*v_), expected); }

void JsonView::require_object() const {
  if (!v_->is_object()) fail("an object");
}
void JsonView::require_array() const {
  if (!v_->is_array()) fail("an array");
}

bool JsonView::has(const std::string& key) const { return v_->is_object() && v_->contains(key); }

JsonView JsonView::at(const std::string& key) const {
  require_object();
  auto it = v_->find(key);
  if (it == v_->end()) throw InputError(where(key), "no such key", "key \"" + key + "\"");
  return JsonView(*it, file_, path_.empty() ? key : path_ + "." + key);
}

JsonView JsonView::at(std::size_t i) const {
  require_array();
  if (i >= v_->size()) throw InputError(where(), "an array of " + std::to_string(v_->size()), "index " + std::to_string(i));
  return JsonView((*v_)[i], file_, path_ + "[" + std::to_string(i) + "]");
}

std::size_t JsonView::size() const {
  if (!v_->is_array() && !v_->is_object()) fail("an array or object");
  return v_->size();
}

void JsonView::require_format(const std::string& expected) const {
  require_object();
  if (!v_->contains("format")) throw InputError(where("format"), "no such key", "\"format\": \"" + expected + "\"");
  const json& f = (*v_)["format"];
  if (!f.is_string() || f.get<std::string>() != expected)
    throw InputError(where("format"), describe(f), "\"" + expected + "\"");
}

void JsonView::refuse_misspelt(const std::set<std::string>& known) const {
  require_object();
  for (auto it = v_->begin(); it != v_->end(); ++it) {
    if (known.count(it.key())) continue;
    for (const auto& k : known) {
      const std::size_t d = edit_distance(it.key(), k);
      if (d > 0 && d <= (k.size() <= 5 ? 1u : 2u)) {
        std::string list;
        for (const auto& a : known) list += (list.empty() ? "" : ", ") + a;
        throw InputError(where(it.key()), "unknown key \"" + it.key() + "\" (a misspelling of \"" + k + "\"?)", "one of: " + list);
      }
    }
  }
}

void JsonView::allow_only(const std::set<std::string>& allowed) const {
  require_object();
  for (auto it = v_->begin(); it != v_->end(); ++it) {
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InputError(where(it.key()), "unknown key \"" + it.key() + "\"", "one of: " + list);
    }
  }
}

std::string JsonView::get_string() const {
  if (!v_->is_string()) fail("a string");
  return v_->get<std::string>();
}
double JsonView::get_number() const {
  if (!v_->is_number()) fail("a number");
  double d = v_->get<double>();
  if (!std::isfinite(d)) fail("a finite number");
  return d;
}
double JsonView::get_nonneg_number() const {
  double d = get_number();
  if (d < 0) fail("a number >= 0");
  return d;
}
long long JsonView::get_int() const {
  if (v_->is_number_unsigned() && v_->get<std::uint64_t>() > std::uint64_t(LLONG_MAX)) fail("an integer below 2^63");
  if (v_->is_number_integer() || v_->is_number_unsigned()) return v_->get<long long>();
  if (v_->is_number_float()) {
    double d = v_->get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9e15) return static_cast<long long>(d);
    fail("an integer");
  }
  fail("an integer");
}
long long JsonView::get_int_in(long long lo, long long hi, const std::string& what) const {
  const std::string expected = fmt::format("{} in [{}, {}]", what, lo, hi);
  if (!v_->is_number()) fail(expected);
  if (v_->is_number_float()) {
    const double d = v_->get<double>();
    if (!std::isfinite(d) || d != std::floor(d) || d < double(lo) || d > double(hi)) fail(expected);
  }
  if (v_->is_number_unsigned() && v_->get<std::uint64_t>() > std::uint64_t(LLONG_MAX)) fail(expected);
  const long long n = get_int();
  if (n < lo || n > hi) fail(expected);
  return n;
}

double JsonView::get_number_in(double lo, double hi, const std::string& what) const {
  const std::string expected = fmt::format("{} in [{}, {}]", what, lo, hi);
  if (!v_->is_number()) fail(expected);
  const double d = v_->get<double>();
  if (!std::isfinite(d) || d < lo || d > hi) fail(expected);
  return d;
}

bool JsonView::get_bool() const {
  if (!v_->is_boolean()) fail("true or false");
  return v_->get<bool>();
}

std::string JsonView::string_or(const std::string& key, const std::string& d) const { return has(key) ? at(key).get_string() : d; }
double JsonView::number_or(const std::string& key, double d) const { return has(key) ? at(key).get_number() : d; }
long long JsonView::int_or(const std::string& key, long long d) const { return has(key) ? at(key).get_int() : d; }
bool JsonView::bool_or(const std::string& key, bool d) const { return has(key) ? at(key).get_bool() : d; }

std::string dump_pretty(const json& j) { return j.dump(2) + "\n"; }
std::string dump_pretty(const ordered_json& j) { return j.dump(2) + "\n"; }

}  // namespace adequa
