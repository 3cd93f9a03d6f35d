#include "harness/util/outdir.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {
namespace fs = std::filesystem;

namespace {

std::string kind_of(const struct stat& st) {
  if (S_ISCHR(st.st_mode)) return "a character device";
  if (S_ISBLK(st.st_mode)) return "a block device";
  if (S_ISFIFO(st.st_mode)) return "a FIFO";
  if (S_ISSOCK(st.st_mode)) return "a socket";
  if (S_ISDIR(st.st_mode)) return "a folder";
  if (S_ISREG(st.st_mode)) return "a regular file";
  return "a special file";
}

bool is_root(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return !ec && c == c.root_path();
}

// The path with a symlink (at the path itself) resolved; `want_dir` decides what the target must be.
fs::path resolve(const fs::path& p, const std::string& flag, bool want_dir) {
  const std::string where = flag + " " + p.string();
  if (p.empty()) throw InputError(flag, "an empty path", want_dir ? "a folder" : "a file");
  if (is_root(p)) throw InputError(where, "the filesystem root", "a folder of its own for the output");
  struct stat lst{};
  if (::lstat(p.c_str(), &lst) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return p;  // created later (its parent is checked when it is)
    throw InputError(where, std::string("an unreadable path (") + std::strerror(errno) + ")", "a path that can be written");
  }
  fs::path target = p;
  struct stat st = lst;
  if (S_ISLNK(lst.st_mode)) {
    std::error_code ec;
    target = fs::canonical(p, ec);
    if (ec || ::stat(target.c_str(), &st) != 0)
      throw InputError(where, "a symlink to a missing target", want_dir ? "a folder (or a symlink to one)" : "a file (or a symlink to one)");
    if (is_root(target)) throw InputError(where, "a symlink to the filesystem root", "a folder of its own for the output");
  }
  bool ok = want_dir ? S_ISDIR(st.st_mode) : S_ISREG(st.st_mode);
  if (!ok) {
    std::string found = kind_of(st);
    if (S_ISLNK(lst.st_mode)) found = "a symlink to " + found + " (" + target.string() + ")";
    throw InputError(where, found, want_dir ? "a folder (absent, or one an earlier command wrote)" : "a regular file (or a new path)");
  }
  if (S_ISLNK(lst.st_mode))
    std::fprintf(stderr, "adequa: note: %s is a symlink: writing into its target %s\n", where.c_str(), target.c_str());
  return target;
}

}  // namespace

fs::path check_output_folder(const fs::path& dir, const std::string& flag) { return resolve(dir, flag, true); }
fs::path check_output_file(const fs::path& file, const std::string& flag) { return resolve(file, flag, false); }

bool may_replace_folder(const fs::path& dir, std::initializer_list<const char*> markers) {
  std::error_code ec;
  if (!fs::exists(dir, ec) || !fs::is_directory(dir, ec) || fs::is_empty(dir, ec)) return true;
  if (fs::exists(dir / FolderLock::kFile, ec)) return true;
  for (const char* m : markers)
    if (fs::exists(dir / m, ec)) return true;
  return false;
}

FolderLock::FolderLock(const fs::path& dir, const std::string& flag) : dir_(check_output_folder(dir, flag)) {
  ensure_writable_dir(dir_);
  const fs::path lock = dir_ / kFile;
  fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd_ < 0) throw InputError(lock.string(), std::string("cannot open the lock file (") + std::strerror(errno) + ")", "a writable output folder");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    int err = errno;
    char buf[32] = {0};
    ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) throw InputError(lock.string(), std::string("a lock that cannot be taken (") + std::strerror(err) + ")", "a lockable output folder");
    std::string pid = n > 0 ? std::string(buf, std::size_t(n)) : std::string();
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    throw InputError(flag + " " + dir.string(),
                     "a folder in use by another adequa (pid " + (pid.empty() ? std::string("unknown") : pid) + ", holding " + lock.string() + ")",
                     "one writer per output folder: wait for that command to end or choose another --out");
  }
  std::string me = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != ssize_t(me.size())) {
    // The lock holds; only the pid shown to a second writer is missing.
  }
}

FolderLock::~FolderLock() { release(); }

void FolderLock::release() {
  if (fd_ < 0) return;
  if (::ftruncate(fd_, 0) != 0) {
    // An unwritable lock file keeps its pid: harmless, the lock itself goes with the descriptor.
  }
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
  fd_ = -1;
}

}  // namespace adequa
