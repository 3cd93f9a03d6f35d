// The real KITTI 00 sample read for what it is (issue 16 item 4; the sample's README gives the
// measurements): the images agree with calib.txt, the published poses of frames 0-13 are a
// constant-velocity fill. What the files can check, and what these tests check with HOOFR's own
// extractor, stereo matcher and PnP: the road triangulates at the camera's mounting height for
// both stereo rigs, the grey rig (cam0/cam1) and the colour rig (cam2/cam3, converted to grey)
// measure the same frame 0 -> 1 motion, and monocular tracking of frames 1-5 keeps the scale that
// stereo gave frame 0.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "test_support.hpp"

using namespace adequa::hoofr;
namespace fs = std::filesystem;

namespace {

// One rectified rig of the sample: its camera (from calib.txt's Pa/Pb) and image folders.
struct Rig {
  Camera cam;
  std::string left, right;
};

Eigen::Matrix<double, 3, 4> projection(const std::string& name) {
  std::ifstream in(adequa::hoofr::test::kitti_sample() / "calib.txt");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(name + ":", 0) == 0) {
      std::istringstream s(line.substr(name.size() + 1));
      Eigen::Matrix<double, 3, 4> p;
      for (int i = 0; i < 12; ++i) s >> p(i / 4, i % 4);
      return p;
    }
  ADD_FAILURE() << "calib.txt has no " << name;
  return Eigen::Matrix<double, 3, 4>::Zero();
}

Rig rig(const std::string& a, const std::string& b, const std::string& left, const std::string& right) {
  const auto pa = projection(a), pb = projection(b);
  Rig r;
  r.cam.fx = pa(0, 0);
  r.cam.fy = pa(1, 1);
  r.cam.cx = pa(0, 2);
  r.cam.cy = pa(1, 2);
  // Baseline from the two cameras' x offsets (P = K [I | t], P(0,3) = fx tx + cx tz).
  r.cam.baseline = (pa(0, 3) - pb(0, 3)) / pa(0, 0);
  r.cam.d_inf = pa(0, 2) - pb(0, 2);
  r.left = left;
  r.right = right;
  return r;
}
Rig grey_rig() { return rig("P0", "P1", "image_0", "image_1"); }
Rig colour_rig() { return rig("P2", "P3", "image_2", "image_3"); }

cv::Mat grey(const std::string& folder, int frame) {
  const fs::path p = adequa::hoofr::test::kitti_sample() / folder / cv::format("%06d.png", frame);
  cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(m.empty()) << p;
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  return m;
}

struct Stereo {
  FeatureSet left;
  std::vector<MapPoint> points;  // left camera frame
};

Stereo stereo_frame(const Rig& r, int frame) {
  const auto x = make_extractor("hoofr", ExtractorOptions{}, default_pairs());
  const cv::Mat li = grey(r.left, frame), ri = grey(r.right, frame);
  Stereo s;
  s.left = x->extract(li, nullptr);
  const FeatureSet right = x->extract(ri, nullptr);
  Tracker t(r.cam, TrackerOptions{});
  s.points = t.stereo_points(s.left, right, li, ri, nullptr);
  return s;
}

// Distance from the camera centre to the road plane. The asphalt right in front of the car has
// few corners for a feature matcher, so the road is measured densely: OpenCV's semi-global
// matcher over the pair, the pixels of the road in front of the car (the lower image rows
// around the principal point) triangulated with the rig's calibration, then RANSAC for the
// dominant plane (inliers within 5 cm) and the least-squares plane of its inliers.
double road_height(const Rig& r) {
  const cv::Mat li = grey(r.left, 0), ri = grey(r.right, 0);
  auto sgbm = cv::StereoSGBM::create(0, 128, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 2, cv::StereoSGBM::MODE_SGBM);
  cv::Mat disp16;
  sgbm->compute(li, ri, disp16);
  std::vector<Eigen::Vector3d> road;
  for (int v = int(r.cam.cy) + 60; v < li.rows - 10; v += 2)
    for (int u = int(r.cam.cx) - 250; u < int(r.cam.cx) + 250; u += 2) {
      const double d = disp16.at<short>(v, u) / 16.0 - r.cam.d_inf;
      if (d <= 1) continue;
      const Eigen::Vector3d X = triangulate(r.cam, u, v, d + r.cam.d_inf);
      if (X.z() > 3 && X.z() < 25) road.push_back(X);
    }
  EXPECT_GE(road.size(), 1000u);
  if (road.size() < 3) return 0;
  std::mt19937 rng(1);
  std::uniform_int_distribution<std::size_t> pick(0, road.size() - 1);
  std::vector<std::size_t> best;
  for (int it = 0; it < 300; ++it) {
    const Eigen::Vector3d a = road[pick(rng)], b = road[pick(rng)], c = road[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < road.size(); ++i)
      if (std::abs(n.dot(road[i] - a)) < 0.05) in.push_back(i);
    if (in.size() > best.size()) best = in;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i : best) mean += road[i];
  mean /= double(best.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i : best) cov += (road[i] - mean) * (road[i] - mean).transpose();
  const Eigen::Vector3d n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  std::cout << "  road plane: " << best.size() << " of " << road.size() << " points, normal " << n.transpose() << "\n";
  return std::abs(n.dot(mean));
}

// Frame 0 -> frame 1 motion of a rig: frame 0's stereo points against frame 1's left features
// (brute-force Hamming with the ratio test), EPnP-RANSAC and refinement.
PnpOutcome motion_0_to_1(const Rig& r) {
  const Stereo s = stereo_frame(r, 0);
  const auto x = make_extractor("hoofr", ExtractorOptions{}, default_pairs());
  const FeatureSet f1 = x->extract(grey(r.left, 1), nullptr);
  std::vector<Descriptor> d;
  for (const MapPoint& p : s.points) d.push_back(p.descriptor);
  const std::vector<Match> ms = match_bruteforce(d, f1.descriptors, MatchOptions{});
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (const Match& m : ms) {
    const Eigen::Vector3d& X = s.points[std::size_t(m.query)].camera;
    obj.emplace_back(float(X.x()), float(X.y()), float(X.z()));
    img.emplace_back(f1.keypoints[std::size_t(m.train)].x, f1.keypoints[std::size_t(m.train)].y);
  }
  return pnp_ransac(r.cam, obj, img, TrackerOptions{});
}

}  // namespace

TEST(HoofrKittiSample, RoadTriangulatesAtTheMountingHeightForBothRigs) {
  if (!adequa::hoofr::test::have_kitti() || !fs::exists(adequa::hoofr::test::kitti_sample() / "image_3/000000.png"))
    GTEST_SKIP() << "shared KITTI sample (with its colour pair) absent";
  // KITTI's cameras are mounted 1.65 m above the road; a disparity offset of 3.6 px (the old
  // account of the sample) would put the road 20 % higher or lower.
  for (const Rig& r : {grey_rig(), colour_rig()}) {
    const double h = road_height(r);
    std::cout << r.left << "/" << r.right << ": baseline " << r.cam.baseline << " m, road " << h << " m below the camera\n";
    RecordProperty(r.left + "_road_height_m", std::to_string(h));
    EXPECT_NEAR(h, 1.65, 0.03) << r.left << "/" << r.right;
  }
}

TEST(HoofrKittiSample, GreyAndColourRigsMeasureTheSameMotion) {
  if (!adequa::hoofr::test::have_kitti() || !fs::exists(adequa::hoofr::test::kitti_sample() / "image_3/000001.png"))
    GTEST_SKIP() << "shared KITTI sample (with its colour pair) absent";
  const PnpOutcome g = motion_0_to_1(grey_rig()), c = motion_0_to_1(colour_rig());
  ASSERT_TRUE(g.ok);
  ASSERT_TRUE(c.ok);
  const double tg = g.pose.translation().norm(), tc = c.pose.translation().norm();
  std::cout << "frame 0 -> 1: grey rig " << tg << " m (" << g.inliers << " inliers), colour rig " << tc << " m (" << c.inliers
            << " inliers)\n";
  RecordProperty("grey_travel_m", std::to_string(tg));
  RecordProperty("colour_travel_m", std::to_string(tc));
  // Two independent rigs (their own baselines, 0.5372 and 0.5323 m, their own images) agree.
  EXPECT_LE(std::abs(tg - tc) / tg, 0.03);
  // And neither travels the 0.86 m a frame of poses.txt's fill-in.
  EXPECT_LT(tg, 0.80);
  EXPECT_LT(tc, 0.80);
}

TEST(HoofrKittiSample, MonocularTrackingKeepsTheStereoScale) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  HoofrSlam alg(HoofrOptions{}, adequa::open_dataset(adequa::hoofr::test::kitti_sample().string()));
  run_graph_inline(alg, DriverOptions{});
  const auto traj = alg.trajectory();
  ASSERT_EQ(traj.size(), 6u);
  // The sample README's grey stereo + PnP travel from frame 0 to frames 1-5 (an OpenCV pipeline
  // independent of this one). Frames 1-5 have no right image: HOOFR-SLAM tracks them against
  // frame 0's stereo points, so their scale is frame 0's.
  const double readme[6] = {0, 0.674, 1.362, 2.078, 2.805, 3.550};
  for (std::size_t k = 1; k < 6; ++k) {
    const double t = traj[k].translation().norm();
    EXPECT_LE(std::abs(t - readme[k]) / readme[k], 0.05) << "frame " << k << ": " << t << " m against " << readme[k] << " m";
    RecordProperty("travel_m_frame_" + std::to_string(k), std::to_string(t));
  }
  // Against poses.txt the run reports what it measures: about 20 % translation error, the
  // ground truth's constant-velocity fill (0.86 m a frame) against the images' 0.67-0.72 m.
  const auto s = alg.summary();
  ASSERT_TRUE(s.contains("metrics"));
  const double e = s["metrics"]["translation_error_percent"];
  EXPECT_TRUE(std::isfinite(e));
  RecordProperty("translation_error_percent_vs_poses_txt", std::to_string(e));
  std::cout << "against poses.txt (frames 0-13 filled in at 0.86 m a frame): " << e << " % translation error\n";
}
