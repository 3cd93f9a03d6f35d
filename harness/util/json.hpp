#pragma once
// Strict JSON reading: every accessor names the file and key path it failed on, the value it
// found and what it expected. Every Adequa file carries "format": "adequa.<kind>/1".
#include <nlohmann/json.hpp>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>

namespace adequa {

using json = nlohmann::json;
// Keeps keys in insertion order (for files people read).
using ordered_json = nlohmann::ordered_json;

// Limits of every JSON document Adequa reads (issue 23): deeper nesting is refused before the
// parser sees it (the library recurses on destruction and dump, and a 16 KB file 8000 levels deep
// printed as 128 MB), and so is a larger file (read without limit, /dev/zero exhausted memory).
inline constexpr std::size_t kJsonMaxDepth = 128;
inline constexpr std::uintmax_t kJsonMaxBytes = std::uintmax_t(256) << 20;

// Parses text (from `where`, used in messages); InputError with the line on a syntax error, on
// nesting deeper than kJsonMaxDepth and on a key given twice in one object (the library keeps the
// last silently).
json parse_json(const std::string& text, const std::string& where);
// Reads (at most kJsonMaxBytes, regular files only) and parses.
json load_json_file(const std::filesystem::path& path);

// Short description of a JSON value's type and content for messages: `string "abc"`, `number 3.5`.
std::string describe(const json& v);

// A cursor into a JSON document that remembers its path ("blocks[2].id") and file.
class JsonView {
 public:
  JsonView(const json& v, std::string file, std::string path = "") : v_(&v), file_(std::move(file)), path_(std::move(path)) {}
  const json& value() const { return *v_; }
  std::string where() const;  // "file: key.path"
  std::string where(const std::string& key) const;

  bool has(const std::string& key) const;
  JsonView at(const std::string& key) const;   // required key of an object
  JsonView at(std::size_t i) const;            // element of an array
  std::size_t size() const;                    // array or object size

  void require_object() const;
  void require_array() const;
  // Checks "format" equals expected ("adequa.graph/1").
  void require_format(const std::string& expected) const;
  // Rejects keys not in allowed, naming the first unknown one.
  void allow_only(const std::set<std::string>& allowed) const;
  // For formats that keep unknown keys (a mapping's metadata): rejects a key that is a near miss
  // of a known one ("splits", "assigment"), which would otherwise be kept and ignored.
  void refuse_misspelt(const std::set<std::string>& known) const;

  std::string get_string() const;
  double get_number() const;
  double get_nonneg_number() const;
  long long get_int() const;  // rejects fractional numbers and integers beyond the signed 64-bit range
  // The same, refused outside [lo, hi] with "expected <what> in [lo, hi]" (no silent wrap when the
  // caller narrows the value).
  long long get_int_in(long long lo, long long hi, const std::string& what) const;
  // A finite number refused outside [lo, hi] with "expected <what> in [lo, hi]".
  double get_number_in(double lo, double hi, const std::string& what) const;
  bool get_bool() const;

  std::string string_or(const std::string& key, const std::string& dflt) const;
  double number_or(const std::string& key, double dflt) const;
  long long int_or(const std::string& key, long long dflt) const;
  bool bool_or(const std::string& key, bool dflt) const;

  [[noreturn]] void fail(const std::string& expected) const;

 private:
  const json* v_;
  std::string file_, path_;
};

// Dumps with 2-space indentation and a trailing newline.
std::string dump_pretty(const json& j);
std::string dump_pretty(const ordered_json& j);

}  // namespace adequa
