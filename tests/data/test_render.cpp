// The renderer: determinism, projection geometry of both camera models, stereo disparity, and
// whether the images have the corners a feature front end needs (OpenCV FAST).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "harness/data/synth/render.hpp"
#include "harness/data/synth/world.hpp"

namespace fs = std::filesystem;
using namespace adequa::synthworld;

namespace {
constexpr double kPi = 3.14159265358979323846;

fs::path out_dir() {
  fs::path d = fs::current_path() / "test_output" / "data";
  fs::create_directories(d);
  return d;
}

const World& street() {
  static World w([] {
    WorldParams p;
    p.seed = 7;
    p.lap_length = 300;
    return p;
  }());
  return w;
}

CameraPose start_pose(const World& w, double z) {
  PlanarPose p = w.route().pose(w.start_s());
  return {p.x, p.y, z, p.yaw};
}

// Corners found by FAST (threshold 20, the ORB default) and how many cells of a gx×gy grid
// hold at least 3 of them.
std::pair<std::size_t, int> corners_and_cells(const cv::Mat& img, int gx, int gy) {
  std::vector<cv::KeyPoint> kps;
  cv::FAST(img, kps, 20, true);
  std::vector<int> count(static_cast<std::size_t>(gx * gy), 0);
  for (const auto& k : kps) {
    int cx = std::min(gx - 1, static_cast<int>(k.pt.x * gx / img.cols));
    int cy = std::min(gy - 1, static_cast<int>(k.pt.y * gy / img.rows));
    ++count[static_cast<std::size_t>(cy * gx + cx)];
  }
  int cells = 0;
  for (int c : count) cells += c >= 3;
  return {kps.size(), cells};
}
}  // namespace

TEST(Render, SameSeedGivesIdenticalImages) {
  WorldParams p;
  p.seed = 11;
  World a(p), b(p);
  PinholeCamera cam;
  RenderOptions opt;
  opt.noise_seed = 5;
  cv::Mat ia = render(a, cam, start_pose(a, 1.65), opt), ib = render(b, cam, start_pose(b, 1.65), opt);
  ASSERT_EQ(ia.size(), ib.size());
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  p.seed = 12;
  World c(p);
  cv::Mat ic = render(c, cam, start_pose(c, 1.65), opt);
  EXPECT_GT(cv::norm(ia, ic, cv::NORM_L1), 0.0) << "another seed should give another world";
}

TEST(Render, StereoFrameLooksLikeAStreet) {
  const World& w = street();
  PinholeCamera cam;
  RenderOptions opt;
  cv::Mat img = render(w, cam, start_pose(w, 1.65), opt);
  cv::imwrite((out_dir() / "stereo_left.png").string(), img);
  auto [n, cells] = corners_and_cells(img, 8, 4);
  EXPECT_GE(n, 500u);
  EXPECT_GE(cells, 20) << "corners should cover most of an 8x4 grid";
  // Sky at the top is bright, the road at the bottom darker.
  EXPECT_GT(cv::mean(img.rowRange(0, 10))[0], cv::mean(img.rowRange(img.rows - 20, img.rows))[0]);
}

TEST(Render, PanoramaLooksLikeAStreet) {
  const World& w = street();
  CylinderCamera cam;
  RenderOptions opt;
  cv::Mat img = render(w, cam, start_pose(w, 1.5), opt);
  cv::imwrite((out_dir() / "panorama.png").string(), img);
  auto [n, cells] = corners_and_cells(img, 8, 2);
  EXPECT_GE(n, 150u);
  EXPECT_GE(cells, 12);
}

namespace {
// One bright box in the flat test world, its near face at x = 20 m, 6 m wide, 5 m tall.
World one_box_world() {
  World w = World::empty(0.3);
  Box b{20, -3, 22, 3, 5.0, Material::Facade, 0, 1.0f, 0};
  w.boxes().push_back(b);
  return w;
}
// First column (scanning right) where a row changes from background to the box, as the
// sub-pixel edge position between the two pixel centres.
double rising_edge(const cv::Mat& img, int row, int threshold) {
  for (int u = 1; u < img.cols; ++u)
    if (img.at<std::uint8_t>(row, u - 1) < threshold && img.at<std::uint8_t>(row, u) >= threshold) return u - 0.5;
  return -1;
}
double falling_edge(const cv::Mat& img, int row, int threshold) {
  for (int u = 1; u < img.cols; ++u)
    if (img.at<std::uint8_t>(row, u - 1) >= threshold && img.at<std::uint8_t>(row, u) < threshold) return u - 0.5;
  return -1;
}
double top_edge(const cv::Mat& img, int col, int threshold) {
  for (int v = 1; v < img.rows; ++v)
    if (img.at<std::uint8_t>(v - 1, col) < threshold && img.at<std::uint8_t>(v, col) >= threshold) return v - 0.5;
  return -1;
}
}  // namespace

TEST(Render, PinholeProjectionGeometry) {
  World w = one_box_world();
  PinholeCamera cam;
  CameraPose pose{0, 0, 1.65, 0};
  RenderOptions opt;
  opt.noise_sigma = 0;
  cv::Mat img = render(w, cam, pose, opt);
  // Pinhole model by hand: camera x to the right = −y world, depth = x world.
  double u_left = cam.cx + cam.fx * (-3.0 / 20.0), u_right = cam.cx + cam.fx * (3.0 / 20.0);
  double v_top = cam.cy - cam.fy * (5.0 - 1.65) / 20.0;
  int thr = static_cast<int>(255 * 0.75);  // between the sky/ground (0.6/0.3) and the box (0.9)
  EXPECT_NEAR(rising_edge(img, 120, thr), u_left, 1.0);
  EXPECT_NEAR(falling_edge(img, 120, thr), u_right, 1.0);
  EXPECT_NEAR(top_edge(img, 600, thr), v_top, 1.0);
  auto p = project(cam, pose, Eigen::Vector3d(20, 3, 5));
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), u_left, 1e-9);
  EXPECT_NEAR(p->y(), v_top, 1e-9);
  // A yawed camera sees the box where the model puts it too.
  CameraPose yawed{0, 0, 1.65, 0.2};
  cv::Mat img2 = render(w, cam, yawed, opt);
  auto q = project(cam, yawed, Eigen::Vector3d(20, -3, 2));
  ASSERT_TRUE(q.has_value());
  EXPECT_NEAR(falling_edge(img2, static_cast<int>(q->y()), thr), q->x(), 1.0);
}

TEST(Render, CylinderProjectionGeometry) {
  World w = one_box_world();
  CylinderCamera cam;
  CameraPose pose{0, 0, 1.5, 0};
  RenderOptions opt;
  opt.noise_sigma = 0;
  cv::Mat img = render(w, cam, pose, opt);
  // Column u (centre u + 0.5) looks at azimuth π − 2π(u + 0.5)/W; elevation slope (cy − v)/f.
  auto column_of = [&](double az) { return cam.width * (kPi - az) / (2 * kPi) - 0.5; };
  double u_left = column_of(std::atan2(3.0, 20.0)), u_right = column_of(std::atan2(-3.0, 20.0));
  double v_top = cam.cy() - cam.f() * (5.0 - 1.5) / std::hypot(20.0, 3.0);
  int thr = static_cast<int>(255 * 0.75);
  int row = static_cast<int>(cam.cy()) - 5;
  EXPECT_NEAR(rising_edge(img, row, thr), u_left, 1.0);
  EXPECT_NEAR(falling_edge(img, row, thr), u_right, 1.0);
  EXPECT_NEAR(top_edge(img, cam.width / 2, thr), cam.cy() - cam.f() * 3.5 / 20.0, 1.0);
  Eigen::Vector2d p = project(cam, pose, Eigen::Vector3d(20, 3, 5));
  EXPECT_NEAR(p.x(), u_left, 1e-9);
  EXPECT_NEAR(p.y(), v_top, 1e-9);
  // Behind the camera: a yaw of π puts the box at the panorama's left and right edges.
  Eigen::Vector2d back = project(cam, CameraPose{0, 0, 1.5, kPi}, Eigen::Vector3d(20, 0, 1.5));
  EXPECT_TRUE(back.x() < 1.0 || back.x() > cam.width - 2.0) << back.x();
}

TEST(Render, StereoDisparityIsFxBaselineOverDepth) {
  const World& w = street();
  PinholeCamera cam;
  RenderOptions opt;
  opt.noise_sigma = 0;
  PlanarPose v = w.route().pose(w.start_s());
  const double b = 0.537;
  double rx = std::sin(v.yaw), ry = -std::cos(v.yaw);
  CameraPose l{v.x - rx * b / 2, v.y - ry * b / 2, 1.65, v.yaw}, r{v.x + rx * b / 2, v.y + ry * b / 2, 1.65, v.yaw};
  cv::Mat depth;
  cv::Mat L = render(w, cam, l, opt, &depth), R = render(w, cam, r, opt);
  cv::imwrite((out_dir() / "stereo_right.png").string(), R);
  std::vector<cv::KeyPoint> kps;
  cv::FAST(L, kps, 20, true);
  const int h = 5;  // 11x11 patches
  std::vector<double> err;
  for (const auto& k : kps) {
    int u = static_cast<int>(std::lround(k.pt.x)), vv = static_cast<int>(std::lround(k.pt.y));
    if (u < h + 80 || vv < h || u >= L.cols - h || vv >= L.rows - h) continue;
    // Only patches on one surface at one depth: the disparity is then a single number.
    cv::Mat dp = depth(cv::Rect(u - h, vv - h, 2 * h + 1, 2 * h + 1));
    double dmin, dmax;
    cv::minMaxLoc(dp, &dmin, &dmax);
    if (!std::isfinite(dmax) || dmax / dmin > 1.01 || dmin > 60) continue;
    double Z = depth.at<float>(vv, u);
    double d_true = cam.fx * b / Z;
    int d0 = static_cast<int>(std::floor(d_true)) - 3;
    cv::Mat patch = L(cv::Rect(u - h, vv - h, 2 * h + 1, 2 * h + 1));
    std::vector<double> ssd;
    for (int d = d0; d <= d0 + 7; ++d) {
      if (u - d - h < 0) break;
      ssd.push_back(cv::norm(patch, R(cv::Rect(u - d - h, vv - h, 2 * h + 1, 2 * h + 1)), cv::NORM_L2SQR));
    }
    if (ssd.size() < 8) continue;
    std::size_t best = static_cast<std::size_t>(std::min_element(ssd.begin(), ssd.end()) - ssd.begin());
    if (best == 0 || best == ssd.size() - 1) continue;
    // Parabola through the three SSD values around the minimum.
    double a = ssd[best - 1], c = ssd[best], e = ssd[best + 1];
    double sub = 0.5 * (a - e) / (a - 2 * c + e);
    err.push_back(std::abs(d0 + static_cast<double>(best) + sub - d_true));
  }
  ASSERT_GE(err.size(), 50u) << "too few single-depth corners to measure";
  std::sort(err.begin(), err.end());
  double median = err[err.size() / 2], p90 = err[err.size() * 9 / 10];
  EXPECT_LT(median, 0.5) << "median disparity error " << median;
  EXPECT_LT(p90, 0.5) << "90th percentile disparity error " << p90 << " over " << err.size() << " corners";
}
