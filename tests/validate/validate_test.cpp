// adequa validate (issue 17, item 2): the rank statistics against hand-computed values, the
// mapping space, the prediction of every mapping of a synthetic graph of known costs against its
// measurement, one quick run on RatSLAM and on HOOFR-SLAM, and bad inputs.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>
#include <set>

#include <fmt/format.h>

#include "harness/graph/graph.hpp"
#include "harness/model/platform.hpp"
#include "harness/report/validate.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;
using namespace adequa::report;

namespace {

fs::path tmp(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_validate_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

struct Result {
  int code;
  std::string out, err;
};

Result run_adequa(const std::string& args, const fs::path& dir) {
  fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

// A platform of this machine's host units only (no accelerator), or with the OpenCL device.
fs::path write_platform(const fs::path& dir, bool opencl) {
  fs::path f = dir / (opencl ? "platform-ocl.json" : "platform.json");
  adequa::Platform::local_default(opencl).save(f.string());
  return f;
}

}  // namespace

// ---- (c) statistics against hand-computed values ---------------------------------------------

TEST(ValidateStats, AverageRanksShareTies) {
  EXPECT_EQ(average_ranks({10, 20, 20, 5}), (std::vector<double>{2, 3.5, 3.5, 1}));
}

TEST(ValidateStats, SpearmanByHand) {
  // x = 1..5, y = 2 1 4 3 5: d = (-1, 1, -1, 1, 0), Σd² = 4, rho = 1 − 6·4 / (5·24) = 0.8.
  EXPECT_NEAR(spearman_rho({1, 2, 3, 4, 5}, {2, 1, 4, 3, 5}), 0.8, 1e-12);
  EXPECT_NEAR(spearman_rho({1, 2, 3}, {30, 20, 10}), -1.0, 1e-12);
  EXPECT_NEAR(spearman_rho({1, 2, 3, 4}, {1, 4, 9, 16}), 1.0, 1e-12);  // monotone, not linear
  // Ties: x ranks (1, 2.5, 2.5, 4), y ranks (1, 2, 3, 4): Pearson of the ranks = 4.5 / sqrt(4.5·5).
  EXPECT_NEAR(spearman_rho({1, 2, 2, 3}, {1, 2, 3, 4}), 4.5 / std::sqrt(4.5 * 5.0), 1e-12);
  EXPECT_TRUE(std::isnan(spearman_rho({1}, {1})));
  EXPECT_TRUE(std::isnan(spearman_rho({1, 1, 1}, {1, 2, 3})));
}

TEST(ValidateStats, KendallTauBByHand) {
  // x = 1..5, y = 2 1 4 3 5: of the 10 pairs 2 are discordant: (8 − 2) / 10 = 0.6.
  EXPECT_NEAR(kendall_tau_b({1, 2, 3, 4, 5}, {2, 1, 4, 3, 5}), 0.6, 1e-12);
  EXPECT_NEAR(kendall_tau_b({1, 2, 3}, {3, 2, 1}), -1.0, 1e-12);
  // x = 1 2 2 3, y = 1 2 3 4: 5 concordant, 0 discordant, one pair tied in x:
  // tau-b = 5 / sqrt((6 − 1)(6 − 0)) = 5 / sqrt(30).
  EXPECT_NEAR(kendall_tau_b({1, 2, 2, 3}, {1, 2, 3, 4}), 5.0 / std::sqrt(30.0), 1e-12);
  EXPECT_TRUE(std::isnan(kendall_tau_b({2, 2}, {1, 3})));
}

TEST(ValidateStats, MapeAndRegretByHand) {
  // |11 − 10| / 10 = 10 %, |18 − 20| / 20 = 10 %, |5 − 4| / 4 = 25 %: mean 15 %.
  EXPECT_NEAR(mape_pct({11, 18, 5}, {10, 20, 4}), 15.0, 1e-12);
  EXPECT_NEAR(mape_pct({11, 3}, {10, 0}), 10.0, 1e-12);  // a zero measurement is skipped
  EXPECT_TRUE(std::isnan(mape_pct({}, {})));
  EXPECT_NEAR(regret(10.5, 10.0), 0.05, 1e-12);
  EXPECT_EQ(regret(10.0, 10.0), 0.0);
  EXPECT_TRUE(std::isnan(regret(1.0, 0.0)));
}

// ---- the mapping space ------------------------------------------------------------------------

TEST(ValidateSpace, EnumeratesAndSamplesEvenlyAndDeterministically) {
  adequa::Graph g;
  g.add_block({.id = "cam", .kinds = {"cpu"}, .io = true});
  g.add_block({.id = "A", .kinds = {"cpu", "cpu_pool", "opencl"}});
  g.add_block({.id = "B", .kinds = {"cpu", "cpu_pool"}});
  adequa::Platform p = adequa::Platform::local_default(true);
  auto cand = candidate_units(g, p);
  ASSERT_EQ(cand.size(), 3u);
  EXPECT_EQ(cand[0], (std::vector<std::string>{"cpu0"}));  // io pinned
  EXPECT_EQ(cand[1].size(), 3u);
  EXPECT_EQ(count_mappings(cand), 6u);
  std::set<std::string> seen;
  for (std::uint64_t i = 0; i < 6; ++i) seen.insert(adequa::json(mapping_at(g, cand, i).assignment).dump());
  EXPECT_EQ(seen.size(), 6u);
  // A filter (no fitted opencl time for A) shrinks the space.
  auto no_ocl = candidate_units(g, p, [](const std::string&, const std::string& u) { return u != "ocl0"; });
  EXPECT_EQ(count_mappings(no_ocl), 4u);
  // Even sampling: one in each stratum, sorted, reproducible; all when there are few.
  auto s = sample_indices(1000, 10, 7);
  ASSERT_EQ(s.size(), 10u);
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_GE(s[k], k * 100);
    EXPECT_LT(s[k], (k + 1) * 100);
  }
  EXPECT_EQ(s, sample_indices(1000, 10, 7));
  EXPECT_NE(s, sample_indices(1000, 10, 8));
  EXPECT_EQ(sample_indices(5, 10, 1), (std::vector<std::uint64_t>{0, 1, 2, 3, 4}));
}

// ---- (d) bad inputs ---------------------------------------------------------------------------

TEST(ValidateCommand, BadInputsExit2NamingTheFlag) {
  const fs::path d = tmp("bad");
  Result r = run_adequa("validate --algorithm nosuch --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("nosuch"), std::string::npos) << r.err;
  r = run_adequa("validate --algorithm synth --max-mappings 0 --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--max-mappings"), std::string::npos) << r.err;
  r = run_adequa("validate --algorithm synth --runs 0 --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--runs"), std::string::npos) << r.err;
  r = run_adequa("validate --algorithm synth --model fast --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--model"), std::string::npos) << r.err;
}

// ---- (a) a synthetic graph of known costs -----------------------------------------------------

// Three blocks in a chain whose costs are known: each busy-waits a given wall time per unit kind
// (synth's "spin_us"), on host units only. Under the sync model a frame is the sum of its blocks'
// times and no transfer crosses a memory space, so the model fitted on all-cpu and all-pool
// predicts every other mapping exactly, up to the timer and the scheduler. The eight mappings'
// frame times are 3.5, 5, ..., 14 ms: 1.5 ms (>= 10 %) apart, so Spearman must be 1 (when the
// machine lets a spin end on time: see below).
TEST(ValidateSynthetic, EveryPredictionMatchesItsMeasurement) {
  const fs::path d = tmp("synthetic");
  adequa::Graph g;
  g.name = "known-costs";
  g.add_block({.id = "A", .kinds = {"cpu", "cpu_pool"}, .params = {{"spin_us", {{"cpu", 8000}, {"cpu_pool", 2000}}}}});
  g.add_block({.id = "B", .kinds = {"cpu", "cpu_pool"}, .params = {{"spin_us", {{"cpu", 1000}, {"cpu_pool", 4000}}}}});
  g.add_block({.id = "C", .kinds = {"cpu", "cpu_pool"}, .params = {{"spin_us", {{"cpu", 500}, {"cpu_pool", 2000}}}}});
  g.connect("A", "out", "B", "in0", 64);
  g.connect("B", "out", "C", "in0", 64);
  g.save((d / "graph.json").string());
  const fs::path out = d / "out";
  Result r = run_adequa("validate --graph " + (d / "graph.json").string() + " --platform " + write_platform(d, false).string() +
                            " --runs 3 --frames 20 --warmup 2 --quiet --out " + out.string(),
                        d);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"validate.md", "validate.json", "validate.csv", "fitted.profile.json"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  json v = adequa::load_json_file(out / "validate.json");
  ASSERT_EQ(v["space"]["feasible_mappings"].get<int>(), 8);
  ASSERT_EQ(v["mappings"].size(), 8u);  // all of them (fewer than --max-mappings)
  EXPECT_EQ(v["fit"]["fed"].size(), 2u);  // all-cpu and all-pool; no accelerator on this platform
  EXPECT_TRUE(v["skipped_single_kind"].contains("all-accel"));
  // Tolerance 5 % on a machine that is not oversubscribed: a spin ends on the wall clock, so load
  // alone does not lengthen it; what is left is the executor's few µs per block and the odd
  // preemption that delays a block's end, averaged over 60 frames. On an oversubscribed machine
  // (load average above the cores, e.g. this shared 2-core VM at nice 19 beside a benchmark) a
  // nice-19 thread waits for the CPU for many ms at a time, within a block as much as between
  // them, and no fixed tolerance is honest: there the prediction must lie within the noise the
  // runs themselves show (the measured mapping's 95 % CI plus that of the fitted mappings), and
  // the strict checks are reported as not made.
  double load1 = 0;
  {
    std::ifstream la("/proc/loadavg");
    la >> load1;
  }
  // The strict checks need a machine that runs nothing else: ctest runs tests in parallel and
  // the load average lags, so they run only when ADEQUA_QUIET_MACHINE=1 says so (and the load
  // agrees); otherwise the prediction must lie within the runs' own noise.
  const char* quiet_env = std::getenv("ADEQUA_QUIET_MACHINE");
  const bool quiet_machine = quiet_env && std::string(quiet_env) == "1" &&
                             load1 < 0.9 * double(std::max(1u, std::thread::hardware_concurrency()));
  json fitted_ci = 0.0;
  for (const auto& m : v["mappings"])
    if (m["in_sample"].get<bool>()) fitted_ci = fitted_ci.get<double>() + m["measured"]["ci95_ms"].get<double>();
  std::vector<double> pred, meas;
  for (const auto& m : v["mappings"]) {
    ASSERT_TRUE(m["ok"].get<bool>()) << m.dump();
    double p = m["predicted_ms"].get<double>(), x = m["measured"]["mean_ms"].get<double>();
    if (quiet_machine) EXPECT_NEAR(p, x, 0.05 * x) << m["id"] << " " << m["assignment"].dump();
    else EXPECT_NEAR(p, x, 0.05 * x + m["measured"]["ci95_ms"].get<double>() + fitted_ci.get<double>()) << m["id"];
    pred.push_back(p);
    meas.push_back(x);
  }
  EXPECT_TRUE(std::isfinite(v["metrics"]["all"]["mape_pct"].get<double>()));
  EXPECT_TRUE(std::isfinite(v["metrics"]["out_of_sample"]["spearman"].get<double>()));
  if (quiet_machine) {
    EXPECT_DOUBLE_EQ(spearman_rho(pred, meas), 1.0);
    EXPECT_DOUBLE_EQ(v["metrics"]["all"]["spearman"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(v["metrics"]["out_of_sample"]["kendall_tau_b"].get<double>(), 1.0);
    EXPECT_LT(v["metrics"]["all"]["mape_pct"].get<double>(), 5.0);
    // The partitioner finds the true optimum (A and C on the pool, B on cpu: 3.5 ms): no regret.
    EXPECT_NEAR(v["regret"].get<double>(), 0.0, 0.05);
  } else {
    std::fprintf(stderr, "load average %.1f on %u cores: the 5 %% and Spearman = 1 checks need a machine that is not oversubscribed; "
                 "checked the predictions against the runs' own noise instead\n", load1, std::thread::hardware_concurrency());
  }
  const std::string md = adequa::read_text_file(out / "validate.md");
  EXPECT_NE(md.find("in sample"), std::string::npos);
  EXPECT_NE(md.find("Regret"), std::string::npos);
  for (const auto& m : v["mappings"]) EXPECT_TRUE(fs::exists(out / m["folder"].get<std::string>() / "records.csv"));
}

// ---- (b) one quick run of each algorithm ------------------------------------------------------

namespace {
void check_report(const fs::path& out) {
  for (const char* f : {"validate.md", "validate.json", "validate.csv"}) ASSERT_TRUE(fs::exists(out / f)) << f;
  json v = adequa::load_json_file(out / "validate.json");
  const std::string md = adequa::read_text_file(out / "validate.md");
  for (const char* s : {"## What the model was fitted on", "## Summary", "## Per mapping", "out of sample", "Regret", "95 % CI"})
    EXPECT_NE(md.find(s), std::string::npos) << s;
  EXPECT_GE(v["mappings"].size(), 3u);
  EXPECT_TRUE(v["metrics"]["all"]["mape_pct"].is_number()) << v["metrics"].dump();
  EXPECT_TRUE(v["metrics"]["all"]["spearman"].is_number()) << v["metrics"].dump();
  EXPECT_TRUE(v["metrics"]["all"]["kendall_tau_b"].is_number()) << v["metrics"].dump();
  EXPECT_TRUE(v["regret"].is_number()) << v.dump();
  EXPECT_FALSE(v["chosen"].is_null());
  EXPECT_GE(v["fit"]["fed"].size(), 1u);
  int ok = 0;
  for (const auto& m : v["mappings"]) ok += m["ok"].get<bool>();
  EXPECT_GE(ok, 3);
}
}  // namespace

TEST(ValidateAlgorithms, RatslamQuick) {
  const fs::path d = tmp("ratslam");
  Result r = run_adequa("dataset synth --kind panoramic --frames 12 --quiet --out " + (d / "pano").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_adequa("validate --algorithm ratslam --dataset " + (d / "pano").string() + " --platform " + write_platform(d, true).string() +
                     " --quick --runs 2 --frames 8 --warmup 1 --max-mappings 6 --quiet --out " + (d / "out").string(),
                 d);
  ASSERT_EQ(r.code, 0) << r.err;
  check_report(d / "out");
}

TEST(ValidateAlgorithms, HoofrQuick) {
  const fs::path d = tmp("hoofr");
  Result r = run_adequa("dataset synth --kind stereo --frames 10 --width 480 --height 160 --quiet --out " + (d / "stereo").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_adequa("validate --algorithm hoofr --dataset " + (d / "stereo").string() + " --platform " + write_platform(d, true).string() +
                     " --quick --runs 2 --frames 6 --warmup 1 --max-mappings 6 --quiet --out " + (d / "out").string(),
                 d);
  ASSERT_EQ(r.code, 0) << r.err;
  check_report(d / "out");
}
