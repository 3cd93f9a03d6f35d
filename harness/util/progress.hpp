#pragma once
// A progress bar for long work: rate and ETA on a terminal (stderr), silent when stderr is not a
// TTY or when disabled. Thread-safe tick().
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace adequa {

class Progress {
 public:
  Progress(std::string label, std::uint64_t total, std::string unit = "frames", bool enabled = true);
  ~Progress();
  void tick(std::uint64_t n = 1);
  void set(std::uint64_t done);
  void set_label(std::string label);
  void finish();
  static bool stderr_is_tty();

 private:
  void draw(bool force);
  std::string label_, unit_;
  std::uint64_t total_;
  std::atomic<std::uint64_t> done_{0};
  bool enabled_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mu_;
};

}  // namespace adequa
