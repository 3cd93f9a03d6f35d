#pragma once
// Output paths (--out): checked before anything is written, and an output folder locked for the
// command's lifetime, so that two commands never write one folder at once (issue 23, item 3).
//   - the filesystem root, device nodes, FIFOs and sockets are refused;
//   - a symlink is resolved to its target, which must exist (a folder for a folder, a regular
//     file for a file), and a note on stderr says where the output goes;
//   - FolderLock takes an advisory flock on DIR/.adequa.lock (holding the holder's pid) for its
//     lifetime; a second writer gets an InputError (exit 2) naming the holder's pid.
#include <filesystem>
#include <initializer_list>
#include <string>

#include "harness/util/error.hpp"

namespace adequa {

// The folder to write for `dir` given to `flag` (the symlink's target when dir is one).
std::filesystem::path check_output_folder(const std::filesystem::path& dir, const std::string& flag = "--out");
// The file to write for `file` given to `flag`: absent or a regular file (a symlink's target).
std::filesystem::path check_output_file(const std::filesystem::path& file, const std::string& flag = "--out");

// True when dir is absent or empty, or holds what an Adequa command wrote: its lock file or one
// of `markers` (file names such as "summary.json").
bool may_replace_folder(const std::filesystem::path& dir, std::initializer_list<const char*> markers);

class FolderLock {
 public:
  static constexpr const char* kFile = ".adequa.lock";
  // Checks dir (check_output_folder), creates it and locks it; InputError naming the holder's pid
  // when another process holds the lock. `what` names the command for the message.
  explicit FolderLock(const std::filesystem::path& dir, const std::string& flag = "--out");
  ~FolderLock();  // empties the lock file (no stale pid is left) and releases the lock
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  const std::filesystem::path& dir() const { return dir_; }
  void release();  // what the destructor does, earlier

  // Runs fn with dir locked; when fn throws an InputError (a bad input) and dir did not exist
  // before, dir is removed, so a bad input leaves no output folder behind. An interruption or an
  // internal failure keeps what was written (partial results are marked as such by their writers).
  template <class Fn>
  static void with_lock(const std::filesystem::path& dir, Fn&& fn, const std::string& flag = "--out") {
    std::error_code ec;
    const bool existed = std::filesystem::exists(std::filesystem::symlink_status(dir, ec));
    FolderLock lock(dir, flag);
    try {
      fn(lock.dir());
    } catch (const InputError&) {
      if (!existed) {
        const std::filesystem::path d = lock.dir();
        lock.release();
        std::filesystem::remove_all(d, ec);
      }
      throw;
    }
  }

 private:
  std::filesystem::path dir_;
  int fd_ = -1;
};

}  // namespace adequa
