#include "harness/util/hash.hpp"

#include <cstdint>

#include <fmt/format.h>

#include "harness/util/fs.hpp"

namespace adequa {
std::string content_hash(std::string_view bytes) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", h);
}
std::string file_hash(const std::filesystem::path& path) { return content_hash(read_text_file(path)); }
}  // namespace adequa
