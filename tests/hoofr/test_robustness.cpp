// Issue 16's fixes at the frames where HOOFR-SLAM failed, each on a short stretch of the rendered
// world where it was measured (harness/data/synth renders any stretch of a drive bit-identical to
// the same frames of the whole dataset). Each test also runs the rule the fix replaced and shows
// the failure, so that it fails before the fix and passes after.
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "algorithms/hoofr/worlds.hpp"
#include "harness/data/synth/generate.hpp"

using namespace adequa::hoofr;
namespace fs = std::filesystem;

namespace {

struct Stretch {
  fs::path dir;
  std::shared_ptr<const adequa::Dataset> ds;
  ~Stretch() { fs::remove_all(dir); }
};

std::unique_ptr<Stretch> render(adequa::synthworld::SynthOptions so, int first, int last, const std::string& tag) {
  so.first_frame = first;
  so.last_frame = last;
  so.progress = false;
  auto s = std::make_unique<Stretch>();
  s->dir = fs::temp_directory_path() / ("hoofr_stretch_" + tag + "_" + std::to_string(::getpid()));
  adequa::synthworld::generate_dataset(so, s->dir);
  s->ds = adequa::open_dataset(s->dir.string());
  return s;
}

// Largest error of the frame-to-frame motion against the ground truth, metres.
double worst_step_error(HoofrSlam& alg, std::int64_t* where) {
  double worst = 0;
  const auto& frames = alg.log().frames;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const Eigen::Isometry3d e0 = pose_from_array(frames[i - 1].pose), e1 = pose_from_array(frames[i].pose);
    const Eigen::Isometry3d& g0 = alg.log().ground_truth.at(frames[i - 1].frame);
    const Eigen::Isometry3d& g1 = alg.log().ground_truth.at(frames[i].frame);
    const double e = ((e0.inverse() * e1).translation() - (g0.inverse() * g1).translation()).norm();
    if (e > worst) {
      worst = e;
      *where = frames[i].frame;
    }
  }
  return worst;
}

}  // namespace

// block-l1-f500-v8-laps-n1-s7 of the benchmark: the first turn starts at frame 427 while the
// constant-velocity model still predicts a straight. The 3x3-cell search around the missed
// prediction kept 249 matches, PnP 21 inliers, and the pose was accepted 2.3 m off. Frames
// 300-440 reproduce it (measured with the old rule: 2.6 m at frame 427; fixed: 0.09 m).
TEST(HoofrRobustness, TurnAfterAStraightIsTrackedNotMispredicted) {
  const WorldSpec w = [] {
    for (const WorldSpec& s : benchmark_worlds(false))
      if (s.name == "block-l1-f500-v8-laps-n1-s7") return s;
    return WorldSpec{};
  }();
  ASSERT_FALSE(w.name.empty());
  const auto st = render(w.synth_options(), 300, 440, "turn");
  HoofrOptions fixed;
  fixed.vocabulary = "none";
  HoofrOptions old = fixed;  // the rule before issue 16: any PnP pose with 15 inliers, no second search
  old.tracking.min_tracked = 15;
  old.tracking.min_inlier_ratio = 0;
  old.tracking.weak_fraction = 0;
  old.tracking.min_relocalised = 15;
  old.tracking.keyframe_rotation_deg = 360;
  HoofrSlam a(old, st->ds), b(fixed, st->ds);
  run_graph_inline(a, DriverOptions{});
  run_graph_inline(b, DriverOptions{});
  std::int64_t fa = -1, fb = -1;
  const double ea = worst_step_error(a, &fa), eb = worst_step_error(b, &fb);
  std::cout << "worst frame-to-frame error: old rule " << ea << " m at frame " << fa << ", fixed " << eb << " m at frame " << fb << "\n";
  EXPECT_GT(ea, 1.0) << "the old rule no longer fails here: the test lost its failing frame";
  EXPECT_LT(eb, 0.15);
  for (const FramePose& p : b.log().frames) EXPECT_NE(p.state, std::uint8_t(TrackState::lost)) << "frame " << p.frame;
}

// The reproduction's street (scenarios/reproduce.json: stereo, one lap, seed 2, 1010 frames) accepted the
// closure of frame 349 to frame 125 (44 PnP inliers; the places are far apart). The keyframes of
// those two frames pass the old verification (PnP-RANSAC, 40 inliers) and fail the new one.
TEST(HoofrRobustness, FalseClosureOfTheReproductionIsRejected) {
  adequa::synthworld::SynthOptions so;
  so.kind = adequa::synthworld::RigKind::Stereo;
  so.laps = 1;
  so.seed = 2;
  so.frames = 1010;  // 10 warm-up + 1000 measured frames
  const auto q = render(so, 349, 351, "q"), m = render(so, 125, 127, "m");
  auto keyframe = [](const Stretch& s, int id, double ts) {
    const auto x = make_extractor("hoofr", ExtractorOptions{}, default_pairs());
    const adequa::Frame f = s.ds->frame(0);
    const FeatureSet lf = x->extract(f.left, nullptr), rf = x->extract(f.right, nullptr);
    Tracker t(Camera{s.ds->calibration()->fx, s.ds->calibration()->fy, s.ds->calibration()->cx, s.ds->calibration()->cy,
                     s.ds->calibration()->baseline},
              TrackerOptions{});
    t.track(0, ts, lf, &rf, f.left, f.right);
    KeyFrame kf = t.keyframes().at(0);
    kf.id = id;
    kf.timestamp = ts;
    return kf;
  };
  const KeyFrame kq = keyframe(*q, 109, 34.9), km = keyframe(*m, 38, 12.5);
  const auto c = q->ds->calibration();
  const Camera cam{c->fx, c->fy, c->cx, c->cy, c->baseline};
  LoopOptions old;  // the verification before issue 16: PnP-RANSAC with 40 inliers
  old.min_inlier_ratio = 0;
  old.min_inliers_3d = 0;
  old.max_distance_m = 1e9;
  const auto vocabulary = std::make_shared<Vocabulary>(Vocabulary::load(default_vocabulary_path()));
  LoopDetector before(vocabulary.get(), cam, old, TrackerOptions{}), after(vocabulary.get(), cam, LoopOptions{}, TrackerOptions{});
  const auto a = before.verify(kq, km);
  const auto b = after.verify(kq, km);
  std::cout << "old verification: " << (a ? "accepted with " + std::to_string(a->inliers) + " inliers of " + std::to_string(a->matches) : "rejected")
            << "; new: " << (b ? "accepted" : "rejected") << "\n";
  EXPECT_TRUE(a.has_value()) << "the old rule no longer accepts this pair: the test lost its failing frames";
  EXPECT_FALSE(b.has_value());
}

// The drift bound of a closure: the correction it asks for against the keyframes' dead-reckoned
// relative pose must be drift the tracker could have made over the path between them (3 % of the
// path plus 1 m; 3 deg plus 3 deg per 100 m).
TEST(HoofrRobustness, ClosureCorrectionIsBoundedByTheDrift) {
  LoopDetector d(nullptr, Camera{718.856, 718.856, 607.19, 185.22, 0.537}, LoopOptions{}, TrackerOptions{});
  auto along = [](double x, double yaw_deg) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(x, 0, 0);
    p.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    return p;
  };
  const Eigen::Isometry3d odometry = along(2.0, 0);  // dead reckoning: the query 2 m from the match
  EXPECT_TRUE(d.plausible(along(1.0, 1), odometry, 100));    // 1 m and 1 deg after 100 m: drift
  EXPECT_TRUE(d.plausible(along(-1.9, 0), odometry, 100));   // 3.9 m <= 1 + 3 % of 100 m
  EXPECT_FALSE(d.plausible(along(-2.1, 0), odometry, 100));  // 4.1 m
  EXPECT_FALSE(d.plausible(along(2.0, 7), odometry, 100));   // 7 deg > 3 + 3
  EXPECT_TRUE(d.plausible(along(2.0, 7), odometry, 200));    // 7 deg <= 3 + 6
  // The false closures: places 24 m and 93 m apart after about 380 m of path.
  EXPECT_FALSE(d.plausible(along(0.5, 0), along(24.5, 0), 376));
  EXPECT_FALSE(d.plausible(along(0.5, 0), along(93.5, 0), 376));
}
