// End-to-end: the synthetic three-lap loop through the executor — loop closures at revisits, map
// error against odometry error, cpu against cpu_pool, determinism, outputs, bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <map>
#include <unistd.h>

#include "run_helpers.hpp"
#include "synthetic_world.hpp"
#include "harness/exec/session.hpp"
#include "harness/util/error.hpp"
#include "harness/util/json.hpp"
#include "harness/util/signal.hpp"

namespace adequa::ratslam {
namespace {
namespace fs = std::filesystem;
using testing::RunOutput;
using testing::SyntheticLoop;

std::shared_ptr<SyntheticLoop> world() {
  static auto w = std::make_shared<SyntheticLoop>();
  return w;
}

TEST(RatslamRun, ThreeLapsCloseLoopsAndBeatOdometry) {
  for (std::string compat : {"", "openratslam"}) {
    SCOPED_TRACE("compat=" + compat);
    const char* dbg = std::getenv("RATSLAM_TEST_OUT");  // keep the outputs for a look
    fs::path out = dbg ? fs::path(dbg) / (compat.empty() ? "fixed" : compat) : fs::path();
    RunOutput r = testing::run_ratslam(world(), "new_college", compat, "cpu", -1, out);
    std::printf("[%s] %s\n", compat.empty() ? "fixed" : compat.c_str(), r.summary.dump().c_str());
    EXPECT_GT(r.summary["templates"].get<int>(), 20);
    EXPECT_GT(r.summary["experiences"].get<int>(), 20);
    ASSERT_TRUE(r.summary.contains("map_error_m"));
    EXPECT_LE(r.summary["map_error_m"].get<double>(), 0.5 * r.summary["odometry_error_m"].get<double>());
    // At least one CREATE_EDGE to an experience of an earlier lap in every revisit lap.
    const int lap = world()->frames_per_lap();
    const int laps = int(world()->size()) / lap;
    for (int k = 1; k < laps; ++k) {
      int closures = 0;
      for (auto [f, dst] : r.record.closures)
        if (f >= k * lap && f < (k + 1) * lap && r.record.nodes[dst].frame < f - lap / 2) ++closures;
      EXPECT_GE(closures, 1) << "lap " << k;
    }
  }
}

const RunOutput& cached(const std::string& mode) {
  static std::map<std::string, RunOutput> runs;
  auto it = runs.find(mode);
  if (it == runs.end()) it = runs.emplace(mode, testing::run_ratslam(world(), "new_college", "", mode)).first;
  return it->second;
}

void expect_same_map(const RunRecord& a, const RunRecord& b, double tol) {
  ASSERT_EQ(a.templates, b.templates);
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  ASSERT_EQ(a.links.size(), b.links.size());
  EXPECT_EQ(a.last_state.loop_closures, b.last_state.loop_closures);
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_NEAR(a.nodes[i].x, b.nodes[i].x, tol) << "node " << i;
    EXPECT_NEAR(a.nodes[i].y, b.nodes[i].y, tol) << "node " << i;
    EXPECT_EQ(a.nodes[i].vt, b.nodes[i].vt);
  }
  for (std::size_t i = 0; i < a.links.size(); ++i) {
    EXPECT_EQ(a.links[i].from, b.links[i].from);
    EXPECT_EQ(a.links[i].to, b.links[i].to);
  }
}

TEST(RatslamRun, CpuPoolGivesTheSameMap) {
  // Template comparison across threads and pose-cell layers across threads reproduce the scalar
  // results bit for bit (no sum is reordered), so the maps agree far below the 1e-6 m asked for.
  expect_same_map(cached("cpu").record, cached("multicore").record, 1e-9);
}

TEST(RatslamRun, TwoRunsAreIdentical) {
  RunOutput again = testing::run_ratslam(world(), "new_college", "", "cpu");
  expect_same_map(cached("cpu").record, again.record, 0.0);
  EXPECT_EQ(cached("cpu").summary, again.summary);
}

SessionOptions session_options(const fs::path& out, const std::string& mode, std::int64_t frames) {
  SessionOptions so;
  so.exec.frames = frames;
  so.exec.progress = false;
  so.out = out;
  so.name = "ratslam";
  so.mode = mode;
  so.trace = false;
  return so;
}

TEST(RatslamRun, OutputsAndSessionThroughTheExecutor) {
  fs::path out = fs::temp_directory_path() / ("ratslam_session_" + std::to_string(::getpid()));
  fs::remove_all(out);
  RatSlamAlgorithm algo(load_config("new_college", "", json{{"goal_every_frames", 100}}), world());
  SessionOptions so = session_options(out, "multicore", 300);
  Platform p = Platform::local_default(false);
  json s = run_session(algo, p, mapping_for_mode("multicore", algo, p), so);
  for (const char* k : {"templates", "experiences", "links", "loop_closures", "map_error_m", "odometry_error_m"})
    EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_TRUE(load_json_file(out / "summary.json").contains("experiences"));
  json map = load_json_file(out / "experience_map.json");
  EXPECT_EQ(map["format"], "adequa.ratslam-map/1");
  EXPECT_EQ(map["nodes"].size(), s["experiences"].get<std::size_t>());
  EXPECT_EQ(map["links"].size(), s["links"].get<std::size_t>());
  EXPECT_TRUE(map["nodes"][0].contains("template"));
  for (const char* f : {"map_trajectory.tum", "map_trajectory.kitti", "odometry_trajectory.tum", "odometry_trajectory.kitti"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // FB4 planned towards goals at earlier experiences every 100 frames.
  ASSERT_TRUE(s.contains("goals"));
  EXPECT_GE(s["goals"]["set"].get<int>(), 1);
  fs::remove_all(out);
}

// An algorithm's own summary counts frames too (those of its last run). When a run is interrupted
// part-way, that count must not replace the session's protocol frames in summary.json, or
// --resume refuses the folder ("frames: found 363, expected 1000") — the full reproduction met
// exactly this on HOOFR-SLAM's accel step.
TEST(RatslamRun, InterruptedSessionResumesWithTheProtocolFrames) {
  struct InterruptAt final : Observer {
    int run;
    std::int64_t frame;
    InterruptAt(int r, std::int64_t f) : run(r), frame(f) {}
    void on_frame_end(int r, std::int64_t f) override {
      if (r == run && f == frame) request_interrupt();
    }
  };
  fs::path out = fs::temp_directory_path() / ("ratslam_resume_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Platform p = Platform::local_default(false);
  auto options = [&](bool resume) {
    SessionOptions so = session_options(out, "cpu", 40);
    so.exec.warmup = 5;
    so.exec.runs = 3;
    so.resume = resume;
    return so;
  };
  {
    RatSlamAlgorithm algo(load_config("new_college", "", json{}), world());
    InterruptAt stop(1, 17);
    SessionOptions so = options(false);
    so.extra.push_back(&stop);
    EXPECT_THROW(run_session(algo, p, mapping_for_mode("cpu", algo, p), so), Interrupted);
    clear_interrupt();
  }
  json first = load_json_file(out / "summary.json");
  EXPECT_TRUE(first["interrupted"].get<bool>());
  EXPECT_EQ(first["frames"], 40);
  EXPECT_EQ(first["runs_complete"], 1);
  ASSERT_TRUE(first.contains("last_run_frames"));
  EXPECT_GT(first["last_run_frames"].get<int>(), 0);  // RatSLAM's own count includes the warm-up
  RatSlamAlgorithm algo(load_config("new_college", "", json{}), world());
  json s = run_session(algo, p, mapping_for_mode("cpu", algo, p), options(true));
  EXPECT_FALSE(s["interrupted"].get<bool>());
  EXPECT_EQ(s["runs_complete"], 3);
  EXPECT_EQ(s["resumed_from_run"], 1);
  EXPECT_EQ(s["frames"], 40);
  fs::remove_all(out);
}

TEST(RatslamRun, BadInputIsAnInputErrorAndWritesNothing) {
  fs::path out = fs::temp_directory_path() / ("ratslam_bad_" + std::to_string(::getpid()));
  auto expect_error = [&](std::shared_ptr<const Dataset> ds, const std::string& needle) {
    fs::remove_all(out);
    try {
      testing::run_ratslam(ds, "new_college", "", "cpu", 40, out);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out / "experience_map.json"));
    EXPECT_FALSE(fs::exists(out / "map_trajectory.tum"));
  };
  auto resized = std::make_shared<SyntheticLoop>();
  resized->resize_at_ = 20;  // images change size mid-sequence
  expect_error(resized, "frame 20");
  auto missing = std::make_shared<SyntheticLoop>();
  missing->missing_odometry_at_ = 25;  // an odometry row is missing
  expect_error(missing, "no odometry for frame 25");
  auto none = std::make_shared<SyntheticLoop>();
  none->no_odometry_ = true;  // no odometry at all, preset wants it
  try {
    RatSlamAlgorithm algo(load_config("new_college", ""), none);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("odometry"), std::string::npos);
  }
  // A crop outside the images is rejected before the run starts.
  EXPECT_THROW(RatSlamAlgorithm(load_config("st_lucia", ""), world()), InputError);
  fs::remove_all(out);
}

TEST(RatslamRun, GraphDeclaresBlocksPortsAndBytes) {
  RatSlamAlgorithm nc(load_config("new_college", ""), nullptr);
  const Graph& g = nc.graph();
  for (const char* b : {"Source", "FB1", "FB2", "FB3", "FB4", "FB5", "Sink"}) EXPECT_NE(g.find(b), nullptr) << b;
  EXPECT_EQ(g.find("VO"), nullptr);
  EXPECT_TRUE(g.block("FB1").has_kind("cpu_pool"));
  EXPECT_TRUE(g.block("FB3").has_kind("cpu_pool"));
  EXPECT_FALSE(g.block("FB5").has_kind("cpu_pool"));
  bool image_edge = false;
  for (const auto& e : g.edges)
    if (e.from == "Source" && e.to == "FB1") image_edge = e.bytes == sizeof(ImageHeader) + 600u * 150u;
  EXPECT_TRUE(image_edge);
  int delayed = 0;
  for (const auto& e : g.edges) delayed += e.delay == 1;
  EXPECT_EQ(delayed, 4);  // FB3 → FB2 centre, FB5 → FB4 state, nodes, links
  RatSlamAlgorithm sl(load_config("st_lucia", ""), nullptr);
  ASSERT_NE(sl.graph().find("VO"), nullptr);
  EXPECT_EQ(sl.graph().block("Source").outputs.count("odom"), 0u);
}

}  // namespace
}  // namespace adequa::ratslam
