// HOOFR-SLAM as a graph: the real KITTI sample (tracking accuracy, monocular frames), cpu versus
// cpu_pool, record round trips, and bad input (sizes, calibration, no matches, CLI exit codes).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <limits>

#include <numbers>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/io.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "test_support.hpp"

using namespace adequa::hoofr;
namespace fs = std::filesystem;

namespace {
HoofrOptions quick_options() {
  HoofrOptions o;
  return o;
}
std::shared_ptr<const adequa::Dataset> kitti() { return adequa::open_dataset(adequa::hoofr::test::kitti_sample().string()); }
#ifdef ADEQUA_BINARY
int run_cli(const std::string& args) {
  const std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " >/dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
#endif
}  // namespace

TEST(HoofrRecords, KeyframeAndFeatureRoundTrip) {
  KeyFrame kf;
  kf.id = 3;
  kf.previous = 2;
  kf.frame = 31;
  kf.timestamp = 3.1;
  kf.pose.translation() = Eigen::Vector3d(1, 2, 3);
  kf.features.width = 100;
  kf.features.height = 50;
  for (int i = 0; i < 5; ++i) {
    kf.features.keypoints.push_back(Keypoint{float(i), float(2 * i), 1.f, std::uint8_t(i % 3), std::uint8_t(i * 10), 0});
    Descriptor d;
    d.set_bit(i * 7);
    kf.features.descriptors.push_back(d);
  }
  MapPoint p;
  p.feature = 4;
  p.camera = Eigen::Vector3d(0.5, -0.25, 12.0);
  kf.points.push_back(p);
  const auto bytes = pack_keyframe(kf);
  EXPECT_EQ(bytes.size(), keyframe_bytes(5, 1));
  const KeyFrame k2 = unpack_keyframe(bytes);
  EXPECT_EQ(k2.id, 3);
  EXPECT_EQ(k2.previous, 2);
  EXPECT_EQ(k2.frame, 31);
  ASSERT_EQ(k2.points.size(), 1u);
  EXPECT_EQ(k2.points[0].descriptor.bits, kf.features.descriptors[4].bits);
  EXPECT_NEAR((k2.points[0].world - Eigen::Vector3d(1.5, 1.75, 15.0)).norm(), 0, 1e-6);
  std::vector<std::byte> fb(feature_bytes(5));
  pack_features(kf.features, fb);
  const FeatureSet f2 = unpack_features(fb, "test");
  EXPECT_EQ(f2.size(), 5u);
  EXPECT_EQ(f2.width, 100);
  EXPECT_THROW(unpack_features(std::span<const std::byte>(fb.data(), 40), "short"), adequa::InputError);
}

namespace {
// An independent estimate of the sample's camera path: OpenCV StereoSGBM depth at ORB corners of
// frame 0, ORB cross-checked matches to frame k, solvePnPRansac. It shares no code with HOOFR-SLAM.
std::vector<Eigen::Vector3d> sgbm_reference() {
  const auto root = adequa::hoofr::test::kitti_sample();
  const cv::Mat l = cv::imread((root / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat r = cv::imread((root / "image_1/000000.png").string(), cv::IMREAD_GRAYSCALE);
  auto sgbm = cv::StereoSGBM::create(0, 96, 7, 8 * 49, 32 * 49, 1, 0, 10, 100, 2);
  cv::Mat disp;
  sgbm->compute(l, r, disp);
  const double fx = 718.856, cx = 607.1928, cy = 185.2157, bf = 386.1448;
  auto orb = cv::ORB::create(3000);
  std::vector<cv::KeyPoint> k0;
  cv::Mat d0;
  orb->detectAndCompute(l, cv::noArray(), k0, d0);
  std::vector<Eigen::Vector3d> out{Eigen::Vector3d::Zero()};
  for (int f = 1; f <= 5; ++f) {
    const cv::Mat im = cv::imread((root / "image_0" / cv::format("%06d.png", f)).string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::KeyPoint> k1;
    cv::Mat d1;
    orb->detectAndCompute(im, cv::noArray(), k1, d1);
    cv::BFMatcher bfm(cv::NORM_HAMMING, true);
    std::vector<cv::DMatch> ms;
    bfm.match(d0, d1, ms);
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (const auto& m : ms) {
      const auto a = k0[std::size_t(m.queryIdx)].pt;
      const short dv = disp.at<short>(int(a.y), int(a.x));
      if (dv <= 16) continue;
      const double z = bf / (dv / 16.0);
      obj.emplace_back(float((a.x - cx) * z / fx), float((a.y - cy) * z / fx), float(z));
      img.push_back(k1[std::size_t(m.trainIdx)].pt);
    }
    cv::Mat rv, tv;
    cv::solvePnPRansac(obj, img, cv::Matx33d(fx, 0, cx, 0, fx, cy, 0, 0, 1), cv::noArray(), rv, tv, false, 200, 2.0, 0.99);
    cv::Mat R;
    cv::Rodrigues(rv, R);
    const cv::Mat c = -R.t() * tv;
    out.emplace_back(c.at<double>(0), c.at<double>(1), c.at<double>(2));
  }
  return out;
}
}  // namespace

TEST(HoofrSlamKitti, TracksTheRealSample) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  HoofrSlam alg(quick_options(), kitti());
  alg.graph().validate("hoofr");
  run_graph_inline(alg, DriverOptions{});
  const auto s = alg.summary();
  ASSERT_EQ(s["frames"], 6);
  EXPECT_EQ(s["keyframes"], 1);  // only frame 0 has a right image: frames 1-5 are monocular
  EXPECT_EQ(s["lost_frames"], 0);
  ASSERT_TRUE(s.contains("metrics"));
  const auto traj = alg.trajectory();
  // (1) Within 5 % of an independent stereo + PnP estimate of the same images, at every frame.
  const auto ref = sgbm_reference();
  for (std::size_t k = 1; k < 6; ++k)
    EXPECT_LE((traj[k].translation() - ref[k]).norm() / ref[k].norm(), 0.05) << "frame " << k << ": " << traj[k].translation().transpose()
                                                                              << " vs " << ref[k].transpose();
  // (2) Against poses.txt: the direction of travel agrees within 5 degrees. The distance does
  // not: both estimates travel about 0.68 m a frame where poses.txt says 0.86 m, because KITTI's
  // published poses of frames 0-13 are a constant-velocity fill (the sample's README; the images
  // are consistent with calib.txt: test_kitti_sample.cpp).
  const Eigen::Vector3d g5(-2.343818e-01, -1.419150e-01, 4.291335e+00);
  const double angle = std::acos(traj[5].translation().normalized().dot(g5.normalized())) * 180 / std::numbers::pi;
  EXPECT_LT(angle, 5.0) << s.dump();
  RecordProperty("translation_error_percent_vs_poses_txt", std::to_string(double(s["metrics"]["translation_error_percent"])));
  for (const FramePose& p : alg.log().frames) {
    EXPECT_NE(p.state, std::uint8_t(TrackState::lost));
    if (p.frame > 0) {
      EXPECT_GE(p.inliers, 50) << "frame " << p.frame;
    }
  }
  const auto dir = fs::temp_directory_path() / ("hoofr_run_" + std::to_string(::getpid()));
  alg.end_run(0, dir, true);
  EXPECT_TRUE(fs::exists(dir / "trajectory.txt"));
  EXPECT_TRUE(fs::exists(dir / "trajectory.tum"));
  EXPECT_TRUE(fs::exists(dir / "keyframes.json"));
  std::ifstream in(dir / "trajectory.txt");
  int lines = 0;
  for (std::string l; std::getline(in, l);) ++lines;
  EXPECT_EQ(lines, 6);
  fs::remove_all(dir);
}

TEST(HoofrSlamKitti, CpuAndCpuPoolGiveTheSameTrajectory) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  HoofrSlam a(quick_options(), kitti()), b(quick_options(), kitti());
  run_graph_inline(a, DriverOptions{.kind = "cpu"});
  run_graph_inline(b, DriverOptions{.kind = "cpu_pool", .threads = 2});
  const auto ta = a.trajectory(), tb = b.trajectory();
  ASSERT_EQ(ta.size(), tb.size());
  for (std::size_t i = 0; i < ta.size(); ++i) EXPECT_LT((ta[i].translation() - tb[i].translation()).norm(), 1e-6) << "frame " << i;
}

TEST(HoofrSlamKitti, OrbExtractorRunsTheSamePipeline) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  HoofrOptions o = quick_options();
  o.extractor = "orb";
  o.vocabulary = "none";
  HoofrSlam alg(o, kitti());
  run_graph_inline(alg, DriverOptions{});
  const auto s = alg.summary();
  EXPECT_EQ(s["extractor"], "orb");
  const auto ref = sgbm_reference();
  const auto traj = alg.trajectory();
  EXPECT_LE((traj[5].translation() - ref[5]).norm() / ref[5].norm(), 0.05) << s.dump();
}

TEST(HoofrSlamBadInput, DifferentSizesMissingCalibrationAndNoMatches) {
  using adequa::hoofr::test::MemoryDataset;
  auto ds = std::make_shared<MemoryDataset>();
  ds->calib = adequa::hoofr::test::kitti_calibration();
  adequa::Frame f;
  f.left = adequa::hoofr::test::random_texture(640, 360, 1);
  f.right = cv::Mat(300, 500, CV_8UC1, cv::Scalar(0));
  ds->frames.push_back(f);
  {
    HoofrSlam alg(quick_options(), ds);
    EXPECT_THROW(run_graph_inline(alg, DriverOptions{}), adequa::InputError);
  }
  auto nocal = std::make_shared<MemoryDataset>(*ds);
  nocal->calib.reset();
  EXPECT_THROW(HoofrSlam(quick_options(), nocal), adequa::InputError);
  // A stereo pair with no matches (a blank right image), then frames with texture: no crash,
  // the first frames are reported as not tracked and the map starts when stereo works.
  auto blank = std::make_shared<MemoryDataset>();
  blank->calib = adequa::hoofr::test::kitti_calibration();
  for (int i = 0; i < 3; ++i) {
    adequa::Frame g;
    g.index = i;
    g.timestamp = 0.1 * i;
    g.left = adequa::hoofr::test::random_texture(640, 360, 2);
    g.right = i == 0 ? cv::Mat(360, 640, CV_8UC1, cv::Scalar(0)) : g.left.clone();
    blank->frames.push_back(g);
  }
  HoofrSlam alg(quick_options(), blank);
  ASSERT_NO_THROW(run_graph_inline(alg, DriverOptions{}));
  ASSERT_EQ(alg.log().frames.size(), 3u);
  EXPECT_EQ(alg.log().frames[0].state, std::uint8_t(TrackState::initialising));
  EXPECT_EQ(alg.log().frames[0].stereo_points, 0);
}

#ifdef ADEQUA_BINARY
TEST(HoofrCli, BadInputExitsTwo) {
  const auto dir = fs::temp_directory_path() / ("hoofr_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir / "image_0");
  cv::imwrite((dir / "image_0/000000.png").string(), adequa::hoofr::test::random_texture(320, 200, 1));
  EXPECT_EQ(run_cli("run --algorithm hoofr --dataset " + dir.string() + " --out " + (dir / "out").string()), 2);  // no calib.txt
  adequa::write_file_atomic(dir / "H.txt", "1 0 0\n0 1\n");
  EXPECT_EQ(run_cli("features eval --image1 " + (dir / "image_0/000000.png").string() + " --image2 " + (dir / "image_0/000000.png").string() +
                    " --homography " + (dir / "H.txt").string()),
            2);
  adequa::write_file_atomic(dir / "voc.bin", "ADQVOC1\nnot a vocabulary at all, just some bytes here");
  adequa::write_file_atomic(dir / "calib.txt",
                            "P0: 718.856 0 607.19 0 0 718.856 185.21 0 0 0 1 0\nP1: 718.856 0 607.19 -386.14 0 718.856 185.21 0 0 0 1 0\n");
  adequa::write_file_atomic(dir / "times.txt", "0.0\n");
  adequa::write_file_atomic(dir / "preset.json", "{\"vocabulary\": \"" + (dir / "voc.bin").string() + "\"}");
  EXPECT_EQ(run_cli("run --algorithm hoofr --dataset " + dir.string() + " --preset " + (dir / "preset.json").string() + " --out " +
                    (dir / "out2").string()),
            2);
  fs::remove_all(dir);
}
#endif
