#include "harness/util/progress.hpp"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

namespace adequa {

bool Progress::stderr_is_tty() { return ::isatty(2) == 1; }

Progress::Progress(std::string label, std::uint64_t total, std::string unit, bool enabled)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), enabled_(enabled && stderr_is_tty()),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() { finish(); }

void Progress::tick(std::uint64_t n) {
  done_ += n;
  if (enabled_) draw(false);
}

void Progress::set(std::uint64_t done) {
  done_ = done;
  if (enabled_) draw(false);
}

void Progress::set_label(std::string label) {
  std::lock_guard lk(mu_);
  label_ = std::move(label);
}

void Progress::draw(bool force) {
  std::lock_guard lk(mu_);
  auto now = std::chrono::steady_clock::now();
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  double secs = std::chrono::duration<double>(now - start_).count();
  std::uint64_t done = done_.load();
  double rate = secs > 0 ? done / secs : 0.0;
  double frac = total_ ? std::min(1.0, double(done) / double(total_)) : 0.0;
  int width = 30, filled = int(frac * width);
  std::string bar(filled, '#');
  bar += std::string(width - filled, '.');
  std::string eta = (rate > 0 && total_ > done) ? fmt::format("ETA {:.0f}s", (total_ - done) / rate) : "";
  std::fprintf(stderr, "\r%s [%s] %llu/%llu %s %.1f %s/s %s   ", label_.c_str(), bar.c_str(),
               (unsigned long long)done, (unsigned long long)total_, unit_.c_str(), rate, unit_.c_str(), eta.c_str());
  std::fflush(stderr);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (enabled_) {
    draw(true);
    std::fprintf(stderr, "\n");
  }
}

}  // namespace adequa
