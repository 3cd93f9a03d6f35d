#include "harness/report/cpu_load.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

namespace {

std::vector<std::string_view> fields(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t p = 0;
  while (p <= line.size()) {
    if (sep == ' ') {
      while (p < line.size() && (line[p] == ' ' || line[p] == '\t')) ++p;
      if (p == line.size()) break;
    }
    std::size_t e = sep == ' ' ? line.find_first_of(" \t", p) : line.find(sep, p);
    out.push_back(line.substr(p, e == std::string_view::npos ? std::string_view::npos : e - p));
    if (e == std::string_view::npos) break;
    p = e + 1;
  }
  return out;
}

template <class T>
bool to_num(std::string_view s, T* v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

// Each line of text with its 1-based number.
template <class F>
void for_lines(const std::string& text, F f) {
  std::size_t p = 0, n = 0;
  while (p < text.size()) {
    std::size_t e = text.find('\n', p);
    std::string_view l(text.data() + p, (e == std::string::npos ? text.size() : e) - p);
    p = e == std::string::npos ? text.size() : e + 1;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    f(l, ++n);
  }
}

}  // namespace

std::vector<CpuTicks> parse_proc_stat(const std::string& text, const std::string& where) {
  std::vector<CpuTicks> out;
  for_lines(text, [&](std::string_view l, std::size_t n) {
    // "cpuN" followed by a digit; "cpu " (all cpus together) and other keys (intr, ctxt, ...) are skipped.
    if (l.size() < 4 || l.substr(0, 3) != "cpu" || !std::isdigit((unsigned char)l[3])) return;
    auto f = fields(l, ' ');
    if (f.size() < 5) throw InputError(fmt::format("{}: line {}", where, n), fmt::format("{} counters", f.size() - 1), "at least 4 (user nice system idle)");
    std::uint64_t v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (std::size_t i = 1; i < f.size() && i <= 8; ++i)
      if (!to_num(f[i], &v[i - 1]))
        throw InputError(fmt::format("{}: line {}, counter {}", where, n, i), "\"" + std::string(f[i]) + "\"", "a non-negative integer (clock ticks)");
    CpuTicks t;
    t.cpu = std::string(f[0]);
    t.user = v[0], t.nice = v[1], t.system = v[2], t.idle = v[3], t.iowait = v[4], t.irq = v[5], t.softirq = v[6], t.steal = v[7];
    out.push_back(std::move(t));
  });
  return out;
}

double busy_pct(const CpuTicks& a, const CpuTicks& b) {
  if (b.total() <= a.total() || b.busy() < a.busy()) return std::nan("");
  return 100.0 * double(b.busy() - a.busy()) / double(b.total() - a.total());
}

std::vector<CpuLoadSample> load_samples(const std::vector<std::pair<double, std::vector<CpuTicks>>>& readings) {
  std::vector<CpuLoadSample> out;
  for (std::size_t k = 1; k < readings.size(); ++k)
    for (const CpuTicks& now : readings[k].second)
      for (const CpuTicks& before : readings[k - 1].second)
        if (before.cpu == now.cpu) {
          double p = busy_pct(before, now);
          if (!std::isnan(p)) out.push_back({readings[k].first, now.cpu, p});
        }
  return out;
}

std::vector<CpuLoadRow> parse_cpu_load_csv(const std::string& text, const std::string& where) {
  std::vector<CpuLoadRow> rows;
  for_lines(text, [&](std::string_view l, std::size_t n) {
    if (n == 1) {
      if (l != "run,time_s,cpu,busy_pct") throw InputError(where + ": line 1", "\"" + std::string(l.substr(0, 60)) + "\"", "the header run,time_s,cpu,busy_pct");
      return;
    }
    if (l.empty()) return;
    auto f = fields(l, ',');
    CpuLoadRow r{};
    if (f.size() != 4 || !to_num(f[0], &r.run) || f[2].empty()) throw InputError(fmt::format("{}: line {}", where, n), "\"" + std::string(l) + "\"", "run,time_s,cpu,busy_pct");
    try {
      r.time_s = std::stod(std::string(f[1]));
      r.busy_pct = std::stod(std::string(f[3]));
    } catch (const std::exception&) {
      throw InputError(fmt::format("{}: line {}", where, n), "\"" + std::string(l) + "\"", "numbers in time_s and busy_pct");
    }
    r.cpu = std::string(f[2]);
    rows.push_back(std::move(r));
  });
  return rows;
}

PerCoreLoadSampler::PerCoreLoadSampler(fs::path dir, bool resume, double interval_ms, fs::path stat_file)
    : dir_(std::move(dir)), stat_file_(std::move(stat_file)), interval_ms_(interval_ms) {
  std::vector<CpuTicks> probe;
  if (!read(&probe, &unavailable_) && unavailable_.empty()) unavailable_ = stat_file_.string() + " has no per-cpu lines";
  if (resume && fs::exists(dir_ / "cpu_load.csv")) {
    for (const auto& r : parse_cpu_load_csv(read_text_file(dir_ / "cpu_load.csv"), (dir_ / "cpu_load.csv").string()))
      complete_[r.run].push_back({r.time_s, r.cpu, r.busy_pct});
  }
}

PerCoreLoadSampler::~PerCoreLoadSampler() {
  if (thread_.joinable()) stop();
}

bool PerCoreLoadSampler::read(std::vector<CpuTicks>* out, std::string* why) const {
  std::ifstream in(stat_file_);
  if (!in) {
    *why = stat_file_.string() + " is not readable here";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  try {
    *out = parse_proc_stat(ss.str(), stat_file_.string());
  } catch (const InputError& e) {
    *why = e.what();
    return false;
  }
  return !out->empty();
}

void PerCoreLoadSampler::start() {
  readings_.clear();
  stopping_ = false;
  t0_ = std::chrono::steady_clock::now();
  std::vector<CpuTicks> first;
  std::string ignored;  // a reading that fails mid-run is skipped: the interval just grows
  if (read(&first, &ignored)) readings_.push_back({0.0, std::move(first)});
  thread_ = std::thread([this] {
    std::unique_lock lk(mu_);
    const auto step = std::chrono::duration<double, std::milli>(interval_ms_);
    auto next = t0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(step);
    while (!cv_.wait_until(lk, next, [this] { return stopping_; })) {
      std::vector<CpuTicks> now;
      std::string ignored;
      double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
      if (read(&now, &ignored)) readings_.push_back({t, std::move(now)});
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(step);
    }
  });
}

std::vector<std::pair<double, std::vector<CpuTicks>>> PerCoreLoadSampler::stop() {
  {
    std::lock_guard lk(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
  // The last reading at the run's end, so a run shorter than one interval still has one.
  std::vector<CpuTicks> last;
  std::string ignored;
  double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  if (read(&last, &ignored)) readings_.push_back({t, std::move(last)});
  return std::move(readings_);
}

void PerCoreLoadSampler::on_run_begin(int run) {
  if (!available()) return;
  complete_.erase(complete_.lower_bound(run), complete_.end());  // a run redone replaces what was there
  if (thread_.joinable()) stop();
  start();
}

void PerCoreLoadSampler::on_run_end(const RunInfo& info) {
  if (!available() || !thread_.joinable()) {
    write_files();
    return;
  }
  std::vector<CpuLoadSample> s = load_samples(stop());
  if (info.complete) {
    complete_[info.run] = std::move(s);
  } else {
    std::string csv = kCpuLoadHeader;
    for (const auto& x : s) csv += fmt::format("{},{:.3f},{},{:.2f}\n", info.run, x.time_s, x.cpu, x.busy_pct);
    ensure_writable_dir(dir_);
    write_file_atomic(dir_ / "cpu_load.partial.csv", csv);
  }
  write_files();
}

void PerCoreLoadSampler::write_files() {
  ensure_writable_dir(dir_);
  json meta = {{"format", "adequa.cpu-load/1"},
               {"source", stat_file_.string()},
               {"available", available()},
               {"interval_ms", interval_ms_},
               {"what", "per cpu: 100 x (busy ticks) / (all ticks) between consecutive readings of the per-cpu counters, busy = user + nice + "
                        "system + irq + softirq + steal; whole machine (every process, not only this run); time_s = end of the interval, "
                        "seconds since the run began (warm-up frames included)"}};
  if (!available()) {
    meta["reason"] = unavailable_;
    write_file_atomic(dir_ / "cpu_load.json", dump_pretty(meta));
    return;
  }
  std::string csv = kCpuLoadHeader;
  json runs = json::array();
  for (const auto& [run, samples] : complete_) {
    runs.push_back(run);
    for (const auto& x : samples) csv += fmt::format("{},{:.3f},{},{:.2f}\n", run, x.time_s, x.cpu, x.busy_pct);
  }
  meta["runs"] = runs;
  write_file_atomic(dir_ / "cpu_load.csv", csv);
  write_file_atomic(dir_ / "cpu_load.json", dump_pretty(meta));
}

}  // namespace adequa::report
