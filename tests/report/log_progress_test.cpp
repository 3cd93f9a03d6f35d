// harness/report: the log of every reproduce invocation (reproduce_log.json) and the time-left
// estimate of the progress line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "harness/report/eta.hpp"
#include "harness/report/reproduce_log.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;
using namespace adequa::report;

namespace {
fs::path tmp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_replog_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
}  // namespace

TEST(ReproduceLog, KeepsEveryInvocationAndSaysWhatEachRanAndReused) {
  fs::path out = tmp_dir("log");
  {
    ReproduceLog log(out, {{"command", "adequa reproduce --runs 4"}, {"resume", false}, {"only", json::array()}});
    EXPECT_EQ(log.index(), 1);
    // Written at once: an invocation killed outright is still in the log, as never finished.
    json now = load_reproduce_log(out);
    ASSERT_EQ(now["invocations"].size(), 1u);
    EXPECT_EQ(now["invocations"][0]["status"], "running");
    log.step({{"step", "ratslam: cpu"}, {"status", "complete"}, {"action", "ran"}, {"wall_s", 2.0}, {"runs_run", {0, 1, 2, 3}}});
    log.step({{"step", "ratslam: multicore"}, {"status", "interrupted"}, {"action", "ran"}, {"wall_s", 1.0}, {"runs_run", {0, 1}}});
    log.finish("interrupted");
  }
  {
    ReproduceLog log(out, {{"command", "adequa reproduce --runs 4 --resume"}, {"resume", true}, {"only", json::array()}});
    EXPECT_EQ(log.index(), 2);
    log.step({{"step", "ratslam: cpu"}, {"status", "kept (complete)"}, {"action", "reused"}, {"wall_s", 0.0}, {"runs_kept", {0, 1, 2, 3}}});
    log.step({{"step", "ratslam: multicore"}, {"status", "complete (resumed)"}, {"action", "ran"}, {"wall_s", 1.5}, {"runs_run", {1, 2, 3}}, {"runs_kept", {0}}});
    log.finish("complete");
  }
  json j = load_reproduce_log(out);
  EXPECT_EQ(j["format"], "adequa.reproduce-log/1");
  ASSERT_EQ(j["invocations"].size(), 2u);
  const json& a = j["invocations"][0];
  EXPECT_EQ(a["status"], "interrupted");
  EXPECT_TRUE(a.contains("start_utc") && a.contains("end_utc"));
  EXPECT_EQ(a["start_utc"].get<std::string>().size(), 20u);  // 2026-12-13T12:48:12Z
  EXPECT_GE(a["wall_s"].get<double>(), 0.0);
  EXPECT_EQ(j["invocations"][1]["steps"][1]["runs_kept"], json::array({0}));  // json({0}) is 0 under clang, [0] under gcc
  EXPECT_EQ(first_current_invocation(j), 0u);
  std::string md = log_markdown(j);
  EXPECT_NE(md.find("adequa reproduce --runs 4\nadequa reproduce --runs 4 --resume\n"), std::string::npos) << md;
  EXPECT_NE(md.find("| 1 | `adequa reproduce --runs 4` |"), std::string::npos) << md;
  EXPECT_NE(md.find("| interrupted | ratslam: cpu, ratslam: multicore | — |"), std::string::npos) << md;
  EXPECT_NE(md.find("| complete | ratslam: multicore | ratslam: cpu |"), std::string::npos) << md;
  EXPECT_NE(md.find("Total wall time of the 2 invocation(s)"), std::string::npos) << md;
  EXPECT_NE(md.find("| 2 | ratslam: multicore | complete (resumed) | 1 2 3 | 0 |"), std::string::npos) << md;
  // The time the results took: cpu 2.0 s (reused later) + multicore 1.0 s + its resumed 1.5 s.
  EXPECT_DOUBLE_EQ(results_time(j).total_s, 4.5);
  EXPECT_DOUBLE_EQ(results_time(j).per_study_s.at("ratslam"), 4.5);
  EXPECT_NE(md.find("Time the results in this folder took to make: 5 s (4.5 s; ratslam 5 s)"), std::string::npos) << md;
  // A step run again from scratch (nothing kept) replaces what ran of it before; a study apart
  // is counted apart.
  {
    ReproduceLog log(out, {{"command", "adequa reproduce --runs 4 --resume"}, {"resume", true}, {"only", json::array()}});
    log.step({{"step", "ratslam: multicore"}, {"status", "complete"}, {"action", "ran"}, {"wall_s", 3.0}, {"runs_run", {0, 1, 2, 3}}});
    log.step({{"step", "hoofr: cpu"}, {"status", "complete"}, {"action", "ran"}, {"wall_s", 7.0}, {"runs_run", {0, 1, 2, 3}}});
    log.finish("complete");
  }
  j = load_reproduce_log(out);
  EXPECT_DOUBLE_EQ(results_time(j).total_s, 12.0);
  EXPECT_DOUBLE_EQ(results_time(j).per_study_s.at("ratslam"), 5.0);
  EXPECT_DOUBLE_EQ(results_time(j).per_study_s.at("hoofr"), 7.0);

  // A later run without --resume redoes everything: the earlier invocations are superseded and
  // not counted in the total.
  {
    ReproduceLog log(out, {{"command", "adequa reproduce --runs 2"}, {"resume", false}, {"only", json::array()}});
    log.finish("failed", "no dataset");
  }
  j = load_reproduce_log(out);
  EXPECT_EQ(first_current_invocation(j), 3u);
  md = log_markdown(j);
  EXPECT_NE(md.find("superseded by #4"), std::string::npos) << md;
  EXPECT_NE(md.find("failed: no dataset"), std::string::npos) << md;
  EXPECT_NE(md.find("Total wall time of the 1 invocation(s)"), std::string::npos) << md;
  // Not a log: a clear error naming the file.
  adequa::write_file_atomic(out / "reproduce_log.json", R"({"format": "adequa.run/1"})");
  try {
    load_reproduce_log(out);
    FAIL();
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("reproduce_log.json"), std::string::npos) << e.what();
  }
}

TEST(ReproduceLog, DurationsReadAsTime) {
  EXPECT_EQ(human_duration(4.4), "4 s");
  EXPECT_EQ(human_duration(65), "1 min 05 s");
  EXPECT_EQ(human_duration(3 * 3600 + 7 * 60 + 20), "3 h 07 min");
  EXPECT_EQ(human_duration(-1), "?");
}

TEST(ReproduceProgress, TimeLeftFromTheRunsDoneSoFar) {
  RunEta eta;
  eta.add({"ratslam", "cpu", 3});
  eta.add({"ratslam", "multicore", 3});
  eta.add({"ratslam", "accel", 3});
  eta.add({"hoofr", "cpu", 3});
  eta.set_runs(2, 0);  // accel: not available, skipped
  // Nothing timed yet, the first run half done in 2 s: its own rate stands for the session's
  // other runs; the other sessions have no estimate yet.
  RunEta::Estimate e = eta.remaining(0, 0, 2.0, 0.5);
  EXPECT_NEAR(e.seconds, 2.0 + 2 * 4.0, 1e-9);
  EXPECT_EQ(e.unknown_runs, 6);
  EXPECT_EQ(e.unknown_studies, (std::vector<std::string>{"ratslam", "hoofr"}));
  // One run took 4 s: the rest of ratslam is estimated from it (multicore from the study's mean),
  // hoofr stays unknown.
  eta.run_done("ratslam", "cpu", 4.0);
  e = eta.remaining(0, 1, 1.0, 0.25);
  EXPECT_NEAR(e.seconds, (4.0 - 1.0) + 4.0 + 3 * 4.0, 1e-9);
  EXPECT_EQ(e.unknown_runs, 3);
  EXPECT_EQ(eta.label(0, 1, 3, e), "ratslam cpu run 2/3 · all: ~19 s left (+ 3 runs of hoofr not timed yet)");
  // Multicore is slower: its own mean replaces the study's.
  eta.run_done("ratslam", "cpu", 4.0);
  eta.run_done("ratslam", "cpu", 4.0);
  eta.run_done("ratslam", "multicore", 10.0);
  eta.run_done("hoofr", "cpu", 100.0);  // (as if timed earlier)
  e = eta.remaining(1, 1, 0.0, 0.0);
  EXPECT_NEAR(e.seconds, 10.0 + 10.0 + 3 * 100.0, 1e-9);
  EXPECT_EQ(e.unknown_runs, 0);
  EXPECT_EQ(eta.label(1, 1, 3, e), "ratslam multicore run 2/3 · all: ~5 min 20 s left");
  // Before anything can be estimated.
  RunEta fresh;
  fresh.add({"hoofr", "cpu", 20});
  e = fresh.remaining(0, 0, 0.0, 0.0);
  EXPECT_EQ(fresh.label(0, 0, 20, e), "hoofr cpu run 1/20 · all: time left unknown (20 runs not timed yet)");
}
