// The commands end to end: `adequa dataset synth`, `adequa dataset info`, `adequa eval`, with the
// exit codes of the project's contract (0 success, 2 bad input with nothing written).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using namespace adequa;

namespace {
struct Result {
  int rc;
  std::string out;
};

Result run(const std::string& args) {
  std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " 2>/dev/null";
  Result r{-1, ""};
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  int st = ::pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_test_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}
}  // namespace

TEST(Cli, SynthInfoEval) {
  fs::path d = scratch("pano");
  Result g = run("dataset synth --kind panoramic --frames 40 --laps 2 --width 64 --height 16 --seed 3 --quiet --json --out " + d.string());
  ASSERT_EQ(g.rc, 0) << g.out;
  json meta = parse_json(g.out, "stdout");
  EXPECT_EQ(meta["frames"], 40);
  EXPECT_TRUE(fs::exists(d / "meta.json"));

  Result info = run("dataset info --json " + d.string());
  ASSERT_EQ(info.rc, 0);
  json ij = parse_json(info.out, "stdout");
  EXPECT_EQ(ij["kind"], "panoramic");
  EXPECT_EQ(ij["frames"], 40);
  EXPECT_TRUE(ij["odometry"].get<bool>());

  // The ground truth against itself, through the folder and the CSV file.
  Result e = run("eval --gt " + d.string() + " --est " + (d / "groundtruth.csv").string() + " --align 2d --json");
  ASSERT_EQ(e.rc, 0) << e.out;
  json ej = parse_json(e.out, "stdout");
  EXPECT_EQ(ej["format"], "adequa.eval/1");
  EXPECT_LT(ej["ate"]["errors_m"]["rmse"].get<double>(), 1e-9);

  // Loop closures against meta.json's revisits: the exact revisit list is perfect.
  std::string loops = "frame,matched_frame\n";
  for (const auto& r : meta["revisits"]) loops += std::to_string(r["frame"].get<int>()) + "," + std::to_string(r["first_visit_frame"].get<int>()) + "\n";
  write_file_atomic(d.string() + ".loops.csv", loops);
  Result l = run("eval --gt " + d.string() + " --loops " + d.string() + ".loops.csv --json");
  ASSERT_EQ(l.rc, 0) << l.out;
  json lj = parse_json(l.out, "stdout");
  EXPECT_EQ(lj["loops"]["precision"], 1.0);
  EXPECT_EQ(lj["loops"]["recall"], 1.0);
  fs::remove(d.string() + ".loops.csv");
  fs::remove_all(d);
}

TEST(Cli, BadInputExitsTwoAndWritesNothing) {
  fs::path d = scratch("bad");
  EXPECT_EQ(run("dataset synth --kind panoramic --laps 0 --quiet --out " + d.string()).rc, 2);
  EXPECT_FALSE(fs::exists(d));
  EXPECT_EQ(run("dataset synth --kind cube --quiet --out " + d.string()).rc, 2);
  EXPECT_FALSE(fs::exists(d));
  EXPECT_EQ(run("dataset info " + d.string()).rc, 2);
  fs::create_directories(d);
  std::ofstream(d / "gt.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 1\n";
  std::ofstream(d / "est.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n";
  EXPECT_EQ(run("eval --gt " + (d / "gt.txt").string() + " --est " + (d / "est.txt").string()).rc, 2);
  std::ofstream(d / "a.tum") << "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
  std::ofstream(d / "b.tum") << "50 0 0 0 0 0 0 1\n51 1 0 0 0 0 0 1\n52 2 0 0 0 0 0 1\n";
  EXPECT_EQ(run("eval --gt " + (d / "a.tum").string() + " --est " + (d / "b.tum").string()).rc, 2) << "no overlapping timestamps";
  EXPECT_EQ(run("eval --gt " + (d / "a.tum").string() + " --est " + (d / "b.tum").string() + " --plot " + (d / "p.png").string()).rc, 2);
  EXPECT_FALSE(fs::exists(d / "p.png"));
  fs::remove_all(d);
}

TEST(Cli, InfoOnRealKittiSample) {
  fs::path s = fs::path(ADEQUA_SHARED_DATA) / "kitti00-sample";
  if (!fs::exists(s)) GTEST_SKIP();
  Result r = run("dataset info --json " + s.string());
  ASSERT_EQ(r.rc, 0);
  json j = parse_json(r.out, "stdout");
  EXPECT_EQ(j["kind"], "kitti");
  EXPECT_EQ(j["frames"], 6);
  EXPECT_EQ(j["right_images"], 1);
  EXPECT_NEAR(j["calibration"]["baseline_m"].get<double>(), 0.5372, 1e-4);
}

// Issue 23: a plot that fails is a failure (exit 1, no temporary file left), and the report marks
// what it cannot measure instead of printing 0.0000 with n = 0, inf or -nan as results.
TEST(Cli, FailedPlotExitsNonZeroAndEmptyStatisticsAreMarked) {
  fs::path d = scratch("plotfail");
  fs::create_directories(d);
  std::ofstream(d / "a.tum") << "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n";
  const std::string eval = "eval --gt " + (d / "a.tum").string() + " --est " + (d / "a.tum").string() + " --no-kitti";
  Result ok = run(eval);
  ASSERT_EQ(ok.rc, 0) << ok.out;
  fs::path png = d / "p.png";
  ::setenv("ADEQUA_PYTHON", "/bin/false", 1);  // a python that fails: the plot cannot be drawn
  Result r = run(eval + " --plot " + png.string());
  ::unsetenv("ADEQUA_PYTHON");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_FALSE(fs::exists(png));
  for (const auto& e : fs::directory_iterator(d)) EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  for (const auto& e : fs::directory_iterator(d)) EXPECT_EQ(e.path().filename().string().find(".data.json"), std::string::npos) << e.path();
  // An RPE delta longer than the trajectory leaves no pairs: said, not printed as zeros.
  Result empty = run(eval + " --rpe-delta 50");
  if (empty.rc == 0) {
    EXPECT_EQ(empty.out.find("max 0.0000  (n = 0)"), std::string::npos) << "zeros printed as results: " << empty.out;
    EXPECT_EQ(empty.out.find("nan"), std::string::npos) << empty.out;
    EXPECT_EQ(empty.out.find("inf"), std::string::npos) << empty.out;
    EXPECT_NE(empty.out.find("none: no pairs to measure (n = 0)"), std::string::npos) << empty.out;
  } else {
    EXPECT_EQ(empty.rc, 2) << empty.out;
  }
  fs::remove_all(d);
}
