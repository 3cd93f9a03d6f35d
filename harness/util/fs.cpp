#include "harness/util/fs.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa {
namespace fs = std::filesystem;

std::string read_text_file(const fs::path& path, std::uintmax_t max_bytes) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string(), "no such file", "an existing file");
  if (fs::is_directory(path, ec)) throw InputError(path.string(), "a directory", "a file");
  const fs::file_status st = fs::status(path, ec);
  if (!fs::is_regular_file(st)) {
    const char* what = fs::is_fifo(st) ? "a FIFO (named pipe)" : fs::is_character_file(st) ? "a character device"
                       : fs::is_block_file(st) ? "a block device" : fs::is_socket(st) ? "a socket" : "a special file";
    throw InputError(path.string(), what, "a regular file");
  }
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > max_bytes)
    throw InputError(path.string(), fmt::format("a file of {} bytes", size), fmt::format("at most {} bytes (the size limit for this kind of file)", max_bytes));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path.string(), std::string("unreadable file (") + std::strerror(errno) + ")", "a readable file");
  std::string out;
  if (!ec) out.reserve(std::size_t(size));
  char buf[1 << 16];
  // No interrupt check here: a regular file of bounded size is read in well under a second, and
  // after SIGINT the report is still written from the completed runs, which reads their files.
  for (;;) {
    const std::size_t n = std::fread(buf, 1, sizeof buf, f.get());
    if (n == 0) break;
    if (out.size() + n > max_bytes)  // the file grew while it was read
      throw InputError(path.string(), fmt::format("more than {} bytes", max_bytes), fmt::format("at most {} bytes (the size limit for this kind of file)", max_bytes));
    out.append(buf, n);
  }
  if (std::ferror(f.get())) throw InputError(path.string(), std::string("a read error (") + std::strerror(errno) + ")", "a readable file");
  return out;
}

static fs::path temp_for(const fs::path& path) {
  fs::path tmp = path;
  tmp += ".tmp." + std::to_string(::getpid());
  return tmp;
}

AtomicFile::AtomicFile(fs::path path) : path_(std::move(path)), tmp_(temp_for(path_)) {
  f_ = std::fopen(tmp_.c_str(), "wb");
  if (!f_) {
    throw InputError(path_.string(), std::string("cannot create (") + std::strerror(errno) + ")",
                     "a writable location");
  }
}

AtomicFile::~AtomicFile() {
  if (f_) {
    std::fclose(f_);
    std::error_code ec;
    fs::remove(tmp_, ec);
  }
}

void AtomicFile::write(std::string_view s) {
  if (!f_) throw std::logic_error("AtomicFile::write after commit");
  if (std::fwrite(s.data(), 1, s.size(), f_) != s.size())
    throw std::runtime_error("write failed: " + tmp_.string() + ": " + std::strerror(errno));
}

void AtomicFile::commit() {
  if (!f_) return;
  if (std::fflush(f_) != 0) throw std::runtime_error("flush failed: " + tmp_.string());
  ::fsync(::fileno(f_));
  std::fclose(f_);
  f_ = nullptr;
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) {
    fs::remove(tmp_, ec);
    throw std::runtime_error("rename failed: " + path_.string() + ": " + ec.message());
  }
}

void write_file_atomic(const fs::path& path, std::string_view content) {
  AtomicFile f(path);
  f.write(content);
  f.commit();
}

void ensure_writable_dir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir.string(), "a file", "a directory for the output");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "cannot create directory (" + ec.message() + ")", "a writable directory");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(dir.string(), "a directory that is not writable", "a writable directory");
}

}  // namespace adequa
