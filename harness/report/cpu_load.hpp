#pragma once
// CPU load per core over a timed run (the paper's Figs. 8–9): a sampler thread reads the per-cpu
// counters of /proc/stat every ~100 ms between a run's begin and end and writes, beside the run
// records, cpu_load.csv (run,time_s,cpu,busy_pct) and cpu_load.json (where the numbers come from,
// or why there are none). The sampler only reads /proc/stat: it adds no record to the run.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "harness/exec/observer.hpp"
#include "harness/util/json.hpp"

namespace adequa::report {

// One "cpuN" line of /proc/stat, in clock ticks (proc(5)): user nice system idle iowait irq
// softirq steal guest guest_nice. guest and guest_nice are already counted in user and nice, so
// they are not added again.
struct CpuTicks {
  std::string cpu;  // "cpu0", "cpu1", ...
  std::uint64_t user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  std::uint64_t total() const { return user + nice + system + idle + iowait + irq + softirq + steal; }
  std::uint64_t idle_all() const { return idle + iowait; }  // waiting for I/O is not busy
  std::uint64_t busy() const { return total() - idle_all(); }
};

// The per-cpu lines of /proc/stat text (the all-cpu "cpu" line and other keys are skipped);
// InputError naming `where` and the line on a malformed cpuN line (fewer than 4 counters, or a
// counter that is not a number).
std::vector<CpuTicks> parse_proc_stat(const std::string& text, const std::string& where);

// Busy share of one cpu between two readings: 100 × Δbusy / Δtotal; NaN when no tick elapsed (or
// the counters went backwards, e.g. a cpu taken offline and back).
double busy_pct(const CpuTicks& before, const CpuTicks& after);

struct CpuLoadSample {
  double time_s;  // end of the interval, seconds since the run began
  std::string cpu;
  double busy_pct;
};

// Samples between consecutive readings (one per cpu present in both), in order.
std::vector<CpuLoadSample> load_samples(const std::vector<std::pair<double, std::vector<CpuTicks>>>& readings);

// A run's samples as written to cpu_load.csv (rows of `run`), and parsed back; InputError with the
// line number on a malformed row.
struct CpuLoadRow {
  int run;
  double time_s;
  std::string cpu;
  double busy_pct;
};
std::vector<CpuLoadRow> parse_cpu_load_csv(const std::string& text, const std::string& where);
constexpr const char* kCpuLoadHeader = "run,time_s,cpu,busy_pct\n";

// The sampler as an observer of the executor: on_run_begin starts its thread, on_run_end stops it
// and rewrites dir/cpu_load.csv with every complete run's samples (a run that did not complete
// goes to cpu_load.partial.csv, as its records go to records.partial.csv). With `resume`, the
// complete runs already in dir/cpu_load.csv are kept until a run with the same number begins.
class PerCoreLoadSampler final : public Observer {
 public:
  PerCoreLoadSampler(std::filesystem::path dir, bool resume, double interval_ms = 100, std::filesystem::path stat_file = "/proc/stat");
  ~PerCoreLoadSampler() override;
  PerCoreLoadSampler(const PerCoreLoadSampler&) = delete;
  PerCoreLoadSampler& operator=(const PerCoreLoadSampler&) = delete;

  void on_run_begin(int run) override;
  void on_run_end(const RunInfo& info) override;

  bool available() const { return unavailable_.empty(); }
  const std::string& unavailable_reason() const { return unavailable_; }

 private:
  void start();
  std::vector<std::pair<double, std::vector<CpuTicks>>> stop();
  bool read(std::vector<CpuTicks>* out, std::string* why) const;
  void write_files();

  std::filesystem::path dir_, stat_file_;
  double interval_ms_;
  std::string unavailable_;  // "" while /proc/stat reads
  std::map<int, std::vector<CpuLoadSample>> complete_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::chrono::steady_clock::time_point t0_;
  std::vector<std::pair<double, std::vector<CpuTicks>>> readings_;
};

}  // namespace adequa::report
