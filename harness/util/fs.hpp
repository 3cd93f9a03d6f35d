#pragma once
// File helpers with the project's guarantees: reads that name the file in their errors, and
// writes that never leave a partial file (temporary file in the same folder, then rename).
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace adequa {

// Whole file as a string; InputError naming the path when it cannot be read, when it is not a
// regular file (a FIFO or /dev/zero would be read forever) or when it holds more than max_bytes.
// An interrupt (SIGINT/SIGTERM) during the read throws Interrupted.
inline constexpr std::uintmax_t kTextFileMaxBytes = std::uintmax_t(1) << 30;
std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes = kTextFileMaxBytes);

// Writes content to path atomically: path.tmp.<pid> in the same folder, fsync, rename.
void write_file_atomic(const std::filesystem::path& path, std::string_view content);

// Creates dir (and parents) and checks it is writable; InputError naming it otherwise.
void ensure_writable_dir(const std::filesystem::path& dir);

// Streams content to a temporary file and renames it into place on commit(); the destructor
// removes the temporary file if commit() was never called (an exception or an interruption).
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void write(std::string_view s);
  void commit();
  const std::filesystem::path& temp_path() const { return tmp_; }

 private:
  std::filesystem::path path_, tmp_;
  std::FILE* f_ = nullptr;
};

}  // namespace adequa
