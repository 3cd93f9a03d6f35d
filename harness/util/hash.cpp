#include "harness/util/hash.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <vector>

#include <fmt/format.h>

#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"

namespace adequa {
namespace fs = std::filesystem;

namespace {
struct Fnv {
  std::uint64_t h = 1469598103934665603ULL;
  void add(std::string_view bytes) {
    for (unsigned char c : bytes) {
      h ^= c;
      h *= 1099511628211ULL;
    }
  }
  std::string hex() const { return fmt::format("{:016x}", h); }
};

std::string read_prefix(const fs::path& p, std::size_t max) {
  std::ifstream in(p, std::ios::binary);
  std::string s(max, '\0');
  in.read(s.data(), std::streamsize(max));
  s.resize(std::size_t(in.gcount()));
  return s;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}
}  // namespace

std::string content_hash(std::string_view bytes) {
  Fnv f;
  f.add(bytes);
  return f.hex();
}

std::string file_hash(const fs::path& path) { return content_hash(read_text_file(path)); }

std::string folder_manifest_hash(const fs::path& path) {
  std::error_code ec;
  Fnv f;
  if (!fs::is_directory(path, ec)) {
    std::uintmax_t size = fs::file_size(path, ec);
    f.add(fmt::format("file {}\n", ec ? 0 : size));
    f.add(read_prefix(path, 1u << 20));
    return f.hex();
  }
  std::vector<std::pair<std::string, fs::path>> files;
  for (auto it = fs::recursive_directory_iterator(path, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file(ec)) files.emplace_back(fs::relative(it->path(), path, ec).generic_string(), it->path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& [rel, p] : files) {
    std::uintmax_t size = fs::file_size(p, ec);
    if (ec) size = 0;
    f.add(fmt::format("{}\t{}\n", rel, size));
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    bool text = ext == ".json" || ext == ".txt" || ext == ".csv" || ext == ".yaml" || ext == ".yml";
    if (text && size <= (4u << 20)) f.add(read_prefix(p, std::size_t(size)));
  }
  return f.hex();
}

std::string source_commit() {
  std::error_code ec;
  fs::path dotgit = source_dir() / ".git";
  fs::path gitdir = dotgit;
  if (fs::is_regular_file(dotgit, ec)) {  // a worktree: "gitdir: PATH"
    std::string line = trim(read_prefix(dotgit, 4096));
    if (line.rfind("gitdir: ", 0) != 0) return "";
    gitdir = line.substr(8);
    if (gitdir.is_relative()) gitdir = source_dir() / gitdir;
  } else if (!fs::is_directory(dotgit, ec)) {
    return "";
  }
  fs::path common = gitdir;
  if (fs::exists(gitdir / "commondir", ec)) {
    fs::path c = trim(read_prefix(gitdir / "commondir", 4096));
    common = c.is_relative() ? gitdir / c : c;
  }
  std::string head = trim(read_prefix(gitdir / "HEAD", 4096));
  if (head.rfind("ref: ", 0) != 0) return head;  // detached
  std::string ref = head.substr(5);
  for (const fs::path& d : {gitdir, common})
    if (fs::exists(d / ref, ec)) return trim(read_prefix(d / ref, 4096));
  std::istringstream packed(read_prefix(common / "packed-refs", 64u << 20));
  std::string line;
  while (std::getline(packed, line)) {
    auto sp = line.find(' ');
    if (sp != std::string::npos && line.substr(sp + 1) == ref) return line.substr(0, sp);
  }
  return "";
}
}  // namespace adequa
