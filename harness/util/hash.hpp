#pragma once
// Content hashes that tie results to their inputs (FNV-1a 64, printed as 16 hex digits).
#include <filesystem>
#include <string>
#include <string_view>

namespace adequa {
std::string content_hash(std::string_view bytes);
std::string file_hash(const std::filesystem::path& path);
}  // namespace adequa
