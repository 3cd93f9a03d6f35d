// Metrics on hand-made trajectories with known answers (hoofr.md §5.4), trajectory I/O, and the
// topological-map measures.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "harness/eval/evaluate.hpp"
#include "harness/eval/metrics.hpp"
#include "harness/eval/trajectory.hpp"
#include "harness/util/error.hpp"

namespace fs = std::filesystem;
using namespace adequa;
using namespace adequa::eval;

namespace {
constexpr double kPi = 3.14159265358979323846;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_test_eval_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A KITTI-like camera path (x right, y down, z forward): a straight of `n` frames 1 m apart,
// with a gentle curve so that the alignment is well-posed in 3-D.
Trajectory curved_path(std::size_t n) {
  Trajectory t;
  t.format = "kitti";
  double yaw = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = p;
    t.poses.push_back(T);
    t.stamps.push_back(0.1 * i);
    p += T.linear() * Eigen::Vector3d(0, 0, 1.0);
    p.y() += 0.01 * std::sin(0.05 * i);  // a little height change
    yaw += 0.01 * std::sin(0.02 * i);
  }
  return t;
}

Trajectory straight_path(std::size_t n, double step) {
  Trajectory t;
  t.format = "kitti";
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0, 0, step * i);
    t.poses.push_back(T);
    t.stamps.push_back(static_cast<double>(i));
  }
  return t;
}
}  // namespace

TEST(Metrics, EstimateEqualsGroundTruth) {
  Trajectory gt = curved_path(400);
  Association a = associate(gt, gt);
  EXPECT_EQ(a.method, "index");
  EXPECT_NEAR(compute_ate(gt, gt, a, AlignMode::SE3).stats.rmse, 0, 1e-9);
  RpeResult r = compute_rpe(gt, gt, a, {});
  EXPECT_NEAR(r.trans.max, 0, 1e-9);
  EXPECT_NEAR(r.rot_deg.max, 0, 1e-5);  // acos near 1 resolves ~1e-8 rad
  KittiResult k = compute_kitti(gt.poses, gt.poses);
  EXPECT_GT(k.segments.size(), 0u);
  EXPECT_NEAR(k.t_err_percent, 0, 1e-9);
}

TEST(Metrics, RigidOffsetGivesZeroAfterAlignment) {
  Trajectory gt = curved_path(400), est = gt;
  Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
  G.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  G.translation() = Eigen::Vector3d(5, -2, 30);
  for (auto& T : est.poses) T = G * T;
  Association a = associate(gt, est);
  AteResult ate = compute_ate(gt, est, a, AlignMode::SE3);
  EXPECT_LT(ate.stats.rmse, 1e-6);
  // Without alignment the offset shows.
  EXPECT_GT(compute_ate(gt, est, a, AlignMode::None).stats.rmse, 10);
  RpeResult r = compute_rpe(gt, est, a, {});
  EXPECT_LT(r.trans.max, 1e-6);
  KittiResult k = compute_kitti(gt.poses, est.poses);
  EXPECT_LT(k.t_err_percent, 1e-6);
  EXPECT_LT(k.r_err_deg_per_100m, 1e-4);
}

TEST(Metrics, Sim3RecoversScale) {
  Trajectory gt = curved_path(300), est = gt;
  Eigen::Matrix3d R = Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (auto& T : est.poses) T.translation() = 0.25 * (R * T.translation()) + Eigen::Vector3d(1, 2, 3);
  Association a = associate(gt, est);
  AteResult se3 = compute_ate(gt, est, a, AlignMode::SE3), sim3 = compute_ate(gt, est, a, AlignMode::Sim3);
  EXPECT_GT(se3.stats.rmse, 1.0);
  EXPECT_LT(sim3.stats.rmse, 1e-6);
  EXPECT_NEAR(sim3.alignment.s, 4.0, 1e-6);
}

TEST(Metrics, PlanarAlignment) {
  // A planar path (z up) and an estimate rotated about z, shifted and scaled in the plane.
  Trajectory gt, est;
  for (int i = 0; i < 100; ++i) {
    double a = 0.05 * i;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(10 * std::cos(a), 6 * std::sin(a), 0);
    gt.poses.push_back(T);
    Eigen::Isometry3d E = T;
    E.translation() = 2.0 * (Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()) * T.translation()) + Eigen::Vector3d(3, 4, 0);
    est.poses.push_back(E);
  }
  gt.stamps = est.stamps = std::vector<double>(100, 0);
  Association a = associate(gt, est);
  EXPECT_GT(compute_ate(gt, est, a, AlignMode::SE2).stats.rmse, 1.0);
  AteResult s = compute_ate(gt, est, a, AlignMode::Sim2);
  EXPECT_LT(s.stats.rmse, 1e-9);
  EXPECT_NEAR(s.alignment.s, 0.5, 1e-9);
}

TEST(Metrics, KittiScaleDriftIsThePercentage) {
  // 1 % too long everywhere. With 1 m steps the devkit's segment end is the first frame with
  // d > d_f + L, i.e. L + 1 m of path, while the error is divided by L: t/L = 0.01·(L + 1)/L.
  Trajectory gt = straight_path(1001, 1.0), est = straight_path(1001, 1.01);
  KittiResult k = compute_kitti(gt.poses, est.poses);
  double expect = 0;
  for (const auto& s : k.segments) {
    EXPECT_NEAR(s.t_err, 0.01 * (s.length + 1) / s.length, 1e-9);
    expect += 100 * 0.01 * (s.length + 1) / s.length;
  }
  EXPECT_NEAR(k.t_err_percent, expect / k.segments.size(), 1e-9);
  EXPECT_NEAR(k.t_err_percent, 1.0, 0.01);
  EXPECT_NEAR(k.r_err_deg_per_100m, 0.0, 1e-9);
  EXPECT_EQ(k.per_length.size(), 8u);
}

TEST(Metrics, KittiYawDriftIsTheRate) {
  // The estimate turns κ rad per metre while the truth goes straight: r/L = κ on every segment.
  const double kappa = 0.0002;
  Trajectory gt = straight_path(1001, 1.0), est;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i <= 1000; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(kappa * i, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = p;
    est.poses.push_back(T);
    p += T.linear() * Eigen::Vector3d(0, 0, 1.0);
  }
  KittiResult k = compute_kitti(gt.poses, est.poses);
  double expect = 0;  // segments span L + 1 frames of 1 m (see the scale test): r/L = κ(L + 1)/L
  for (const auto& s : k.segments) expect += kappa * (s.length + 1) / s.length;
  EXPECT_NEAR(k.r_err_deg_per_100m, expect / k.segments.size() * 180 / kPi * 100, 1e-6);
  EXPECT_NEAR(k.r_err_deg_per_100m, kappa * 180 / kPi * 100, 0.01);
  EXPECT_GT(k.t_err_percent, 0.0);
}

TEST(Metrics, KittiSegmentLengthsFollowThePath) {
  // A 694.7 m path (KITTI 07's length): only 100..600 m segments exist (hoofr.md §5.1 step 9).
  Trajectory gt = straight_path(1101, 694.70 / 1100);
  KittiResult k = compute_kitti(gt.poses, gt.poses);
  ASSERT_FALSE(k.segments.empty());
  double longest = 0;
  for (const auto& s : k.segments) longest = std::max(longest, s.length);
  EXPECT_EQ(longest, 600.0);
  EXPECT_NEAR(k.path_length, 694.70, 1e-6);
  // Start frames every 10: a 100 m segment from frame f needs f + 159 frames.
  std::size_t n100 = 0;
  for (const auto& s : k.segments) n100 += s.length == 100;
  EXPECT_EQ(n100, 95u);
}

TEST(Metrics, TimestampAssociation) {
  Trajectory gt = curved_path(50), est = gt;
  gt.has_stamps = est.has_stamps = true;
  for (auto& t : est.stamps) t += 0.005;
  Association a = associate(gt, est);
  EXPECT_EQ(a.method, "timestamp");
  EXPECT_EQ(a.pairs.size(), 50u);
  for (auto [i, j] : a.pairs) EXPECT_EQ(i, j);
  for (auto& t : est.stamps) t += 100;
  EXPECT_THROW(associate(gt, est), InputError);
  Trajectory shorter = curved_path(49);
  EXPECT_THROW(associate(curved_path(50), shorter), InputError);
}

TEST(Metrics, RpeKnownOffsetPerFrame) {
  // Each estimated step is 0.1 m too long: frame-to-frame RPE is 0.1 m everywhere.
  Trajectory gt = straight_path(100, 1.0), est = straight_path(100, 1.1);
  Association a = associate(gt, est);
  RpeResult r = compute_rpe(gt, est, a, {1, 'f', 10000});
  EXPECT_EQ(r.trans.n, 98u);  // pairs whose second pose is the last one are dropped
  EXPECT_NEAR(r.trans.mean, 0.1, 1e-9);
  RpeResult m = compute_rpe(gt, est, a, {11, 'm', 10000});  // 11 m of estimated path = 10 frames
  EXPECT_NEAR(m.trans.mean, 1.0, 1e-9);
}

TEST(TrajectoryIo, RoundTripAndErrors) {
  fs::path d = scratch("io");
  Trajectory t = curved_path(20);
  t.has_stamps = true;
  write_tum(d / "a.tum", t);
  write_kitti(d / "a.kitti", t);
  Trajectory a = read_trajectory(d / "a.tum"), b = read_trajectory(d / "a.kitti");
  EXPECT_EQ(a.format, "tum");
  EXPECT_EQ(b.format, "kitti");
  ASSERT_EQ(a.size(), 20u);
  ASSERT_EQ(b.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    EXPECT_LT((a.poses[i].matrix() - t.poses[i].matrix()).norm(), 1e-7);
    EXPECT_LT((b.poses[i].matrix() - t.poses[i].matrix()).norm(), 1e-7);
    EXPECT_NEAR(a.stamps[i], t.stamps[i], 1e-9);
  }
  std::ofstream(d / "bad.tum") << "0 1 2 3 0 0 0 1\n0.1 1 2 3 0 0 0\n";
  try {
    read_trajectory(d / "bad.tum");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.tum:2"), std::string::npos) << e.what();
  }
  std::ofstream(d / "bad.kitti") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 zero\n";
  try {
    read_trajectory(d / "bad.kitti");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.kitti:2"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(TrajectoryIo, RealKittiSample) {
  fs::path s = fs::path(ADEQUA_SHARED_DATA) / "kitti00-sample";
  if (!fs::exists(s)) GTEST_SKIP();
  Trajectory p = read_trajectory(s / "poses.txt");
  ASSERT_EQ(p.size(), 6u);
  EXPECT_TRUE(p.has_stamps) << "times.txt beside poses.txt gives timestamps";
  EXPECT_NEAR(p.poses[5].translation().z(), 4.291335, 1e-6);
  Trajectory d = read_trajectory(s);  // the folder: its ground truth
  ASSERT_EQ(d.size(), 6u);
  EXPECT_NEAR(d.stamps[1], 1.036236e-01, 1e-9);
  Association a = associate(d, p);
  EXPECT_EQ(a.pairs.size(), 6u);
  EXPECT_LT(compute_ate(d, p, a, AlignMode::SE3).stats.rmse, 1e-9);
}

TEST(MapMetrics, MapErrorAndLoopClosures) {
  Trajectory gt;
  for (int i = 0; i < 200; ++i) {
    double a = 2 * kPi * (i % 100) / 100.0;  // two laps of a circle of radius 10
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(10 * std::cos(a), 10 * std::sin(a), 0);
    gt.poses.push_back(T);
    gt.stamps.push_back(0.1 * i);
  }
  std::vector<MapNode> nodes;
  for (int f = 0; f < 100; f += 5) {
    Eigen::Vector3d p = gt.poses[f].translation();
    Eigen::Vector2d q = 0.3 * (Eigen::Rotation2Dd(0.5) * Eigen::Vector2d(p.x(), p.y())) + Eigen::Vector2d(7, -1);
    nodes.push_back({f, static_cast<std::size_t>(f), q.x(), q.y()});
  }
  MapErrorResult m = compute_map_error(nodes, gt);
  EXPECT_LT(m.stats.rmse, 1e-9);
  EXPECT_NEAR(m.alignment.s, 1 / 0.3, 1e-9);
  nodes[3].x += 1.0;  // one node 1 m off in map units
  EXPECT_GT(compute_map_error(nodes, gt).stats.max, 1.0);

  std::vector<LoopDetection> revisits;
  for (std::size_t f = 100; f < 200; ++f) revisits.push_back({f, f - 100});
  std::vector<LoopDetection> det = {{120, 20}, {150, 51}, {160, 10}};  // two right, one wrong
  LoopResult l = loop_closure_pr(det, revisits, gt, 2.0);
  EXPECT_EQ(l.true_positives, 2u);
  EXPECT_EQ(l.false_positives, 1u);
  EXPECT_NEAR(l.precision, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(l.recall, 2.0 / 100.0, 1e-12);
}
