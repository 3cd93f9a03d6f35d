#pragma once
// Content hashes that tie results to their inputs (FNV-1a 64, printed as 16 hex digits).
#include <filesystem>
#include <string>
#include <string_view>

namespace adequa {
std::string content_hash(std::string_view bytes);
std::string file_hash(const std::filesystem::path& path);

// A dataset's manifest hash, cheap for thousands of frames: every file's relative path and size,
// and the bytes of its small text files (metadata, calibration, times, poses: .json .txt .csv
// .yaml .yml of at most 4 MiB). Modification times are left out, so a copied dataset hashes the
// same. A plain file (a video): its size and its first MiB.
std::string folder_manifest_hash(const std::filesystem::path& path);

// The git commit of the source checkout (source_dir()), read from its .git metadata (worktrees
// and packed refs included); "" when it is not a git checkout.
std::string source_commit();
}  // namespace adequa
