// HOOFR-SLAM on stereo sequences the project renders (harness/data/synth): the keyframe rule of
// hoofr.md §3.5 step 4 and a small loop that must be detected and corrected (CI-sized), and the
// 1000-frame two-lap accuracy run of issue 5 (HoofrRenderedSlow: minutes, not for every CI run).
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/util/json.hpp"

using namespace adequa::hoofr;
namespace fs = std::filesystem;

namespace {

struct RenderedRun {
  adequa::json meta, summary;
  std::vector<Eigen::Isometry3d> gt, raw, corrected;  // per processed frame
  std::vector<FramePose> frames;
  std::vector<LoopPair> loop_pairs;
  LoopEvaluation loops;
  TrajectoryMetrics before, after;  // tracked poses as they were produced / final trajectory
};

// Renders a stereo street (KITTI layout) into a temporary folder, runs HOOFR-SLAM on it with the
// inline driver, and removes the folder.
RenderedRun render_and_run(const adequa::synthworld::SynthOptions& so, const HoofrOptions& ho, const std::string& tag) {
  const fs::path dir = fs::temp_directory_path() / ("hoofr_rendered_" + tag + "_" + std::to_string(::getpid()));
  RenderedRun r;
  r.meta = adequa::synthworld::generate_dataset(so, dir);
  {
    std::shared_ptr<const adequa::Dataset> ds = adequa::open_dataset(dir.string());
    HoofrSlam alg(ho, ds);
    run_graph_inline(alg, DriverOptions{});
    r.summary = alg.summary();
    r.frames = alg.log().frames;
    r.corrected = alg.trajectory();
    for (const FramePose& p : r.frames) {
      r.gt.push_back(alg.log().ground_truth.at(p.frame));
      r.raw.push_back(pose_from_array(p.pose));
    }
    for (const LoopCandidate& l : alg.log().loops)
      r.loop_pairs.push_back({alg.log().keyframe_frame.at(l.query), alg.log().keyframe_frame.at(l.match), pose_from_array(l.z)});
  }
  fs::remove_all(dir);
  std::vector<std::int64_t> revisits;
  for (const auto& v : r.meta["revisits"])
    if (v["frame"].get<std::int64_t>() < std::int64_t(r.frames.size())) revisits.push_back(v["frame"].get<std::int64_t>());
  r.loops = evaluate_loops(r.loop_pairs, r.gt, revisits);
  r.before = evaluate_trajectory(r.gt, r.raw);
  r.after = evaluate_trajectory(r.gt, r.corrected);
  return r;
}

// Two laps of one city block (about 146 m a lap), 140 frames a lap (10.4 m/s) at full KITTI
// size: small enough for CI, and the second lap revisits the first. The loop detector's 20 s exclusion
// window is longer than a lap here, so the test shortens it to 6 s.
const RenderedRun& small_loop() {
  static const RenderedRun run = [] {
    adequa::synthworld::SynthOptions so;
    so.kind = adequa::synthworld::RigKind::Stereo;
    so.frames = 280;
    so.laps = 2;
    so.seed = 2;
    so.progress = false;
    HoofrOptions ho;
    ho.loop.exclude_seconds = 6;
    return render_and_run(so, ho, "small");
  }();
  return run;
}

}  // namespace

TEST(HoofrRendered, MostFramesAreNotKeyframes) {
  const RenderedRun& r = small_loop();
  ASSERT_EQ(r.frames.size(), 280u);
  int keyframes = 0, lost = 0;
  for (const FramePose& p : r.frames) {
    keyframes += p.new_keyframe;
    lost += p.state == std::uint8_t(TrackState::lost);
  }
  const double ratio = double(keyframes) / double(r.frames.size());
  RecordProperty("keyframe_ratio", std::to_string(ratio));
  std::cout << "keyframes " << keyframes << " / " << r.frames.size() << " (" << ratio << ")\n";
  // Before the fix of the reference count (tracker.cpp) every frame was a keyframe.
  EXPECT_LT(ratio, 0.5);
  // At most 10 frames (1 s) between keyframes (hoofr.md §3.5 step 4).
  std::int64_t last = 0;
  for (const FramePose& p : r.frames)
    if (p.new_keyframe) {
      EXPECT_LE(p.frame - last, 10) << "frame " << p.frame;
      last = p.frame;
    }
  // The corners of this block are taken at 10 m/s on a 7 m radius (about 9 degrees a frame): a
  // frame may be lost there and is recovered by the next keyframe (seen: 1 of 240 at 12 m/s).
  RecordProperty("lost_frames", lost);
  EXPECT_LE(lost, 2);
}

TEST(HoofrRendered, SmallLoopIsDetectedAndCorrected) {
  const RenderedRun& r = small_loop();
  std::cout << "loops " << r.loops.to_json().dump() << "\nbefore " << r.before.to_json().dump() << "\nafter " << r.after.to_json().dump()
            << "\n";
  EXPECT_GE(r.loops.true_positives, 1) << r.summary["loops"].dump();
  EXPECT_EQ(r.loops.false_positives, 0) << r.summary["loops"].dump();
  EXPECT_EQ(r.loops.events_detected, r.loops.events);
  // Corrected: the final trajectory (keyframes moved by the pose graph) is closer to the ground
  // truth than the poses as tracked before any correction reached them.
  EXPECT_LT(r.after.ate_rmse, r.before.ate_rmse);
  EXPECT_LT(r.after.kitti_t_err, 2.0);
}

// Issue 5's accuracy run: a 1000-frame, two-lap rendered sequence (lighting changes between
// laps). Holds issue 5's accuracy targets: KITTI translation error <= 1 %, rotation <= 0.5 deg
// per 100 m, ATE after loop closure <= 0.5 % of the path, every revisit detected and no false
// loop closure accepted (measured 0.14 %, 0.12 deg/100 m, 0.016 %, 28 closures, P = R = 1).
// Minutes on 2 cores, so `scripts/test --slow` runs it, not every CI run.
TEST(HoofrRenderedSlow, ThousandFrameLoopAccuracy) {
  adequa::synthworld::SynthOptions so;
  so.kind = adequa::synthworld::RigKind::Stereo;
  so.frames = 1000;
  so.laps = 2;
  so.seed = 3;
  so.progress = false;
  const RenderedRun r = render_and_run(so, HoofrOptions{}, "slow");
  int keyframes = 0;
  for (const FramePose& p : r.frames) keyframes += p.new_keyframe;
  std::cout << "keyframes " << keyframes << " / " << r.frames.size() << "\nloops " << r.loops.to_json().dump() << "\nbefore "
            << r.before.to_json().dump() << "\nafter " << r.after.to_json().dump() << "\n";
  RecordProperty("kitti_t_err_percent", std::to_string(r.after.kitti_t_err));
  RecordProperty("kitti_r_err_deg_per_100m", std::to_string(r.after.kitti_r_err));
  RecordProperty("ate_percent_of_path", std::to_string(r.after.ate_percent));
  RecordProperty("loop_precision", std::to_string(r.loops.precision));
  RecordProperty("loop_recall", std::to_string(r.loops.recall));
  EXPECT_LE(r.after.kitti_t_err, 1.0);
  EXPECT_LE(r.after.kitti_r_err, 0.5);
  EXPECT_LE(r.after.ate_percent, 0.5);
  EXPECT_GE(r.loops.true_positives, 1);
  EXPECT_EQ(r.loops.false_positives, 0);
  EXPECT_EQ(r.loops.events_detected, r.loops.events);
  EXPECT_EQ(r.summary.at("lost_frames").get<double>(), 0.0);
}
