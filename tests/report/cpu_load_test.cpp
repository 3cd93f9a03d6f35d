// harness/report/cpu_load: /proc/stat parsing, the busy % arithmetic, and the per-core sampler
// writing a well-formed cpu_load.csv around a short run (and saying why when it cannot).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "harness/report/cpu_load.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using namespace adequa::report;

namespace {

fs::path tmp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_cpuload_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A /proc/stat as Linux 6 prints it (proc(5)), two cores.
const char* kStat =
    "cpu  3293607 18259 629171 475820 3087 0 2388 0 0 0\n"
    "cpu0 1644560 8996 306545 249441 998 0 583 0 0 0\n"
    "cpu1 1649046 9262 322626 226379 2089 0 1804 7 0 0\n"
    "intr 123456 0 9 0\n"
    "ctxt 99999\n"
    "btime 1765600000\n"
    "processes 4242\n";

void burn(double seconds) {
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  volatile double x = 1;
  while (std::chrono::steady_clock::now() < end) x = std::sqrt(x + 1.0);
}

}  // namespace

TEST(CpuLoad, ParsesThePerCpuLinesOfProcStat) {
  auto cpus = parse_proc_stat(kStat, "stat");
  ASSERT_EQ(cpus.size(), 2u);  // the all-cpu "cpu" line and the other keys are not cores
  EXPECT_EQ(cpus[0].cpu, "cpu0");
  EXPECT_EQ(cpus[0].user, 1644560u);
  EXPECT_EQ(cpus[0].nice, 8996u);
  EXPECT_EQ(cpus[0].system, 306545u);
  EXPECT_EQ(cpus[0].idle, 249441u);
  EXPECT_EQ(cpus[0].iowait, 998u);
  EXPECT_EQ(cpus[0].softirq, 583u);
  EXPECT_EQ(cpus[1].cpu, "cpu1");
  EXPECT_EQ(cpus[1].steal, 7u);
  // guest columns are inside user/nice already: not added again.
  EXPECT_EQ(cpus[1].total(), 1649046u + 9262 + 322626 + 226379 + 2089 + 0 + 1804 + 7);
  EXPECT_EQ(cpus[1].busy(), cpus[1].total() - 226379 - 2089);
  // Old kernels print only 4 counters.
  auto old = parse_proc_stat("cpu0 10 0 5 100\n", "stat");
  ASSERT_EQ(old.size(), 1u);
  EXPECT_EQ(old[0].total(), 115u);
  try {
    parse_proc_stat("cpu  1 2 3 4\ncpu0 1 2 x 4\n", "/proc/stat");
    FAIL();
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/stat: line 2, counter 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_proc_stat("cpu0 1 2\n", "stat"), adequa::InputError);
}

TEST(CpuLoad, BusyPercentIsBusyTicksOverAllTicks) {
  CpuTicks a, b;
  a.cpu = b.cpu = "cpu0";
  a.user = 100, a.system = 50, a.idle = 800, a.iowait = 50;
  b.user = 160, b.system = 70, b.idle = 850, b.iowait = 70, b.irq = 5, b.steal = 5;
  // Δbusy = 60 + 20 + 5 + 5 = 90; Δtotal = 90 + 50 + 20 = 160.
  EXPECT_NEAR(busy_pct(a, b), 100.0 * 90 / 160, 1e-12);
  EXPECT_TRUE(std::isnan(busy_pct(a, a)));          // no tick elapsed: nothing to say
  EXPECT_TRUE(std::isnan(busy_pct(b, a)));          // counters went backwards
  CpuTicks idle = a;
  idle.idle += 100;
  EXPECT_DOUBLE_EQ(busy_pct(a, idle), 0.0);
  CpuTicks full = a;
  full.user += 100;
  EXPECT_DOUBLE_EQ(busy_pct(a, full), 100.0);
  // Samples between consecutive readings, one per core present in both.
  CpuTicks c1 = a;
  c1.cpu = "cpu1";
  CpuTicks c1b = c1;
  c1b.idle += 10;
  auto s = load_samples({{0.0, {a, c1}}, {0.1, {b, c1b}}, {0.2, {full}}});
  ASSERT_EQ(s.size(), 2u);  // the third reading's cpu0 went backwards against b: skipped
  EXPECT_EQ(s[0].cpu, "cpu0");
  EXPECT_DOUBLE_EQ(s[0].time_s, 0.1);
  EXPECT_NEAR(s[0].busy_pct, 56.25, 1e-12);
  EXPECT_EQ(s[1].cpu, "cpu1");
  EXPECT_DOUBLE_EQ(s[1].busy_pct, 0.0);
}

TEST(CpuLoad, ParsesItsCsvAndNamesABadLine) {
  auto rows = parse_cpu_load_csv("run,time_s,cpu,busy_pct\n0,0.100,cpu0,12.50\n0,0.100,cpu1,99.00\n", "c.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].cpu, "cpu1");
  EXPECT_DOUBLE_EQ(rows[1].busy_pct, 99.0);
  try {
    parse_cpu_load_csv("run,time_s,cpu,busy_pct\n0,0.1,cpu0,12\n1,zz,cpu0,3\n", "c.csv");
    FAIL();
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv: line 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_cpu_load_csv("time,cpu\n", "c.csv"), adequa::InputError);
}

TEST(CpuLoad, SamplerWritesAWellFormedFileAroundEachRun) {
  std::ifstream probe("/proc/stat");
  if (!probe) GTEST_SKIP() << "/proc/stat is not readable here";
  std::stringstream ss;
  ss << probe.rdbuf();
  std::set<std::string> cores;
  for (const auto& c : parse_proc_stat(ss.str(), "/proc/stat")) cores.insert(c.cpu);
  fs::path dir = tmp_dir("sampler");
  {
    PerCoreLoadSampler s(dir, false, 20);
    ASSERT_TRUE(s.available()) << s.unavailable_reason();
    s.on_run_begin(0);
    burn(0.35);
    s.on_run_end({0, 10, 10, true});
    s.on_run_begin(1);
    burn(0.05);
    s.on_run_end({1, 10, 4, false});  // interrupted: its samples go to cpu_load.partial.csv
  }
  std::string text = adequa::read_text_file(dir / "cpu_load.csv");
  EXPECT_EQ(text.rfind(kCpuLoadHeader, 0), 0u);
  auto rows = parse_cpu_load_csv(text, "cpu_load.csv");
  ASSERT_FALSE(rows.empty());
  std::map<std::string, double> last_t;
  for (const auto& r : rows) {
    EXPECT_EQ(r.run, 0);
    EXPECT_TRUE(cores.count(r.cpu)) << r.cpu;
    EXPECT_GE(r.busy_pct, 0.0);
    EXPECT_LE(r.busy_pct, 100.0);
    EXPECT_GT(r.time_s, last_t[r.cpu]);  // increasing per core
    EXPECT_LT(r.time_s, 5.0);
    last_t[r.cpu] = r.time_s;
  }
  EXPECT_EQ(last_t.size(), cores.size());  // a line for every core
  EXPECT_TRUE(fs::exists(dir / "cpu_load.partial.csv"));
  adequa::json meta = adequa::load_json_file(dir / "cpu_load.json");
  EXPECT_EQ(meta["format"], "adequa.cpu-load/1");
  EXPECT_TRUE(meta["available"].get<bool>());
  EXPECT_EQ(meta["runs"], adequa::json::array({0}));  // json({0}) is 0 under clang, [0] under gcc
  // --resume: the complete run 0 is kept, run 1 is redone and added.
  {
    PerCoreLoadSampler s(dir, true, 20);
    s.on_run_begin(1);
    burn(0.15);
    s.on_run_end({1, 10, 10, true});
  }
  auto rows2 = parse_cpu_load_csv(adequa::read_text_file(dir / "cpu_load.csv"), "cpu_load.csv");
  std::set<int> runs;
  for (const auto& r : rows2) runs.insert(r.run);
  EXPECT_EQ(runs, (std::set<int>{0, 1}));
  EXPECT_EQ(adequa::load_json_file(dir / "cpu_load.json")["runs"], adequa::json({0, 1}));
}

TEST(CpuLoad, UnreadableCountersAreSaidNotDrawn) {
  fs::path dir = tmp_dir("unreadable");
  PerCoreLoadSampler s(dir, false, 20, dir / "no-such-stat");
  EXPECT_FALSE(s.available());
  EXPECT_NE(s.unavailable_reason().find("not readable"), std::string::npos);
  s.on_run_begin(0);
  s.on_run_end({0, 5, 5, true});
  EXPECT_FALSE(fs::exists(dir / "cpu_load.csv"));  // no empty file that would plot as an empty figure
  adequa::json meta = adequa::load_json_file(dir / "cpu_load.json");
  EXPECT_FALSE(meta["available"].get<bool>());
  EXPECT_NE(meta["reason"].get<std::string>().find("no-such-stat"), std::string::npos);
}
