// The dataset generator: what it writes reads back through open_dataset(), is byte-identical for
// one seed, has odometry that integrates to the ground truth, lists its revisits, and refuses bad
// options without leaving files behind.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/videoio.hpp>

#include "harness/data/dataset.hpp"
#include "harness/data/readers.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"

namespace fs = std::filesystem;
using namespace adequa;
using namespace adequa::synthworld;

namespace {
constexpr double kPi = 3.14159265358979323846;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_test_synth_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

SynthOptions small_stereo() {
  SynthOptions o;
  o.kind = RigKind::Stereo;
  o.frames = 24;
  o.laps = 2;
  o.seed = 5;
  o.width = 320;
  o.height = 120;
  o.progress = false;
  return o;
}

SynthOptions small_panoramic() {
  SynthOptions o;
  o.kind = RigKind::Panoramic;
  o.frames = 300;
  o.laps = 2;
  o.seed = 9;
  o.width = 240;
  o.height = 60;
  o.progress = false;
  return o;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }
}  // namespace

TEST(Synth, StereoDatasetReadsBackAsKitti) {
  fs::path d = scratch("stereo");
  json meta = generate_dataset(small_stereo(), d);
  EXPECT_EQ(meta["format"], "adequa.dataset/1");
  EXPECT_EQ(meta["kind"], "stereo");
  EXPECT_EQ(meta["frames"], 24);
  auto ds = open_dataset(d.string());
  ASSERT_EQ(ds->kind(), "kitti");
  ASSERT_EQ(ds->size(), 24u);
  ASSERT_TRUE(ds->has_ground_truth());
  auto c = ds->calibration();
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->fx, 718.856, 1e-6);
  EXPECT_NEAR(c->baseline, 0.537, 1e-9);
  Frame f = ds->frame(5);
  EXPECT_EQ(f.left.cols, 320);
  EXPECT_EQ(f.left.rows, 120);
  EXPECT_EQ(f.right.size(), f.left.size());
  EXPECT_NEAR(f.timestamp, 0.5, 1e-9);
  // KITTI convention: the first pose is the identity; the camera moves along its +z axis.
  Frame f0 = ds->frame(0);
  EXPECT_LT(((*f0.ground_truth) - Eigen::Matrix<double, 3, 4>::Identity()).norm(), 1e-9);
  EXPECT_GT((*ds->frame(1).ground_truth)(2, 3), 0.5);
  // Lap 2 revisits lap 1: every listed revisit points to a first-lap frame.
  ASSERT_GE(meta["revisits"].size(), 8u);
  for (const auto& r : meta["revisits"]) {
    EXPECT_GE(r["frame"].get<int>(), 12);
    EXPECT_LT(r["first_visit_frame"].get<int>(), 12);
  }
  fs::remove_all(d);
}

TEST(Synth, SameSeedSameBytes) {
  fs::path a = scratch("det_a"), b = scratch("det_b");
  SynthOptions o = small_stereo();
  o.frames = 6;
  o.laps = 1;
  generate_dataset(o, a);
  generate_dataset(o, b);
  for (const char* f : {"image_0/000000.png", "image_1/000003.png", "image_0/000005.png", "poses.txt", "calib.txt", "times.txt", "meta.json"})
    EXPECT_EQ(file_hash(a / f), file_hash(b / f)) << f;
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(Synth, PanoramicOdometryIntegratesToGroundTruth) {
  fs::path d = scratch("pano");
  SynthOptions o = small_panoramic();
  o.odometry = parse_odometry_noise("none");
  json meta = generate_dataset(o, d);
  auto ds = open_dataset(d.string());
  ASSERT_EQ(ds->kind(), "panoramic");
  ASSERT_EQ(ds->size(), 300u);
  ASSERT_TRUE(ds->has_odometry());
  ASSERT_TRUE(ds->has_ground_truth());
  auto* p = dynamic_cast<PanoramicDataset*>(ds.get());
  ASSERT_NE(p, nullptr);
  const auto& odo = p->odometry();
  const auto& gt = p->ground_truth();
  EXPECT_EQ(odo[0].v, 0.0);
  EXPECT_EQ(odo[0].omega, 0.0);
  // Mid-interval heading integration (exact on the route's straights and arcs).
  double x = 0, y = 0, yaw = 0, worst = 0, worst_yaw = 0;
  for (std::size_t i = 1; i < odo.size(); ++i) {
    double dt = p->times()[i] - p->times()[i - 1];
    double mid = yaw + 0.5 * odo[i].omega * dt;
    x += odo[i].v * dt * std::cos(mid);
    y += odo[i].v * dt * std::sin(mid);
    yaw += odo[i].omega * dt;
    worst = std::max(worst, std::hypot(x - gt[i].x, y - gt[i].y));
    worst_yaw = std::max(worst_yaw, std::abs(wrap(yaw - gt[i].yaw)));
  }
  EXPECT_LT(worst, 0.05) << "dead reckoning without noise should follow the ground truth";
  EXPECT_LT(worst_yaw, 1e-6);
  // Two laps of a closed loop: the end comes back near the start, and lap 2 revisits lap 1.
  EXPECT_LT(std::hypot(gt.back().x, gt.back().y), 2.0 * meta["step_m"].get<double>());
  EXPECT_GE(meta["revisits"].size(), 140u);
  Frame f = ds->frame(10);
  EXPECT_EQ(f.left.cols, 240);
  ASSERT_TRUE(f.odometry.has_value());
  ASSERT_TRUE(f.ground_truth.has_value());
  EXPECT_NEAR((*f.ground_truth)(0, 3), gt[10].x, 1e-12);
  fs::remove_all(d);
}

TEST(Synth, NoisyOdometryDrifts) {
  fs::path d = scratch("drift");
  SynthOptions o = small_panoramic();
  o.width = 64;
  o.height = 16;
  o.odometry = parse_odometry_noise("0.05,0.01,0.03,0.01");
  generate_dataset(o, d);
  PanoramicDataset ds(d);
  double x = 0, y = 0, yaw = 0;
  for (std::size_t i = 1; i < ds.size(); ++i) {
    double dt = ds.times()[i] - ds.times()[i - 1];
    double mid = yaw + 0.5 * ds.odometry()[i].omega * dt;
    x += ds.odometry()[i].v * dt * std::cos(mid);
    y += ds.odometry()[i].v * dt * std::sin(mid);
    yaw += ds.odometry()[i].omega * dt;
  }
  EXPECT_GT(std::hypot(x - ds.ground_truth().back().x, y - ds.ground_truth().back().y), 1.0);
  fs::remove_all(d);
}

TEST(Synth, BadOptionsWriteNothing) {
  fs::path d = scratch("bad");
  SynthOptions o = small_stereo();
  o.laps = 0;
  EXPECT_THROW(generate_dataset(o, d), InputError);
  EXPECT_FALSE(fs::exists(d));
  o = small_stereo();
  o.lighting = "disco";
  EXPECT_THROW(generate_dataset(o, d), InputError);
  EXPECT_FALSE(fs::exists(d));
  EXPECT_THROW(parse_odometry_noise("0.1"), InputError);
  EXPECT_THROW(parse_odometry_noise("a,b"), InputError);
  // An existing non-empty folder is not overwritten without force.
  fs::create_directories(d);
  std::ofstream(d / "keep.txt") << "mine";
  EXPECT_THROW(generate_dataset(small_stereo(), d), InputError);
  EXPECT_TRUE(fs::exists(d / "keep.txt"));
  EXPECT_FALSE(fs::exists(d / "image_0"));
  fs::remove_all(d);
}

TEST(Readers, PanoramicBadRowsNameTheLine) {
  fs::path d = scratch("panobad");
  SynthOptions o = small_panoramic();
  o.frames = 8;
  o.laps = 1;
  o.width = 64;
  o.height = 16;
  generate_dataset(o, d);
  {
    std::string text = read_text_file(d / "odometry.csv");
    auto pos = text.find("\n3,");
    text.replace(pos + 1, 2, "3,x");  // frame 3's time becomes "x0.3..."
    write_file_atomic(d / "odometry.csv", text);
  }
  try {
    open_dataset(d.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("odometry.csv:5"), std::string::npos) << e.what();
  }
  fs::remove(d / "odometry.csv");
  fs::remove(d / "images" / "000007.png");
  try {
    open_dataset(d.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("groundtruth.csv"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(Readers, VideoWithOdometry) {
  fs::path d = scratch("video");
  fs::create_directories(d);
  // An MJPEG AVI through OpenCV's own writer, plus the odometry CSV beside it.
  {
    SynthOptions o = small_panoramic();
    o.frames = 5;
    o.laps = 1;
    o.width = 64;
    o.height = 16;
    generate_dataset(o, d / "pano");
    cv::VideoWriter vw((d / "drive.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(64, 16), false);
    if (!vw.isOpened()) GTEST_SKIP() << "OpenCV cannot write MJPEG AVI here";
    PanoramicDataset pd(d / "pano");
    for (std::size_t i = 0; i < pd.size(); ++i) vw.write(pd.frame(i).left);
    vw.release();
    fs::copy_file(d / "pano" / "odometry.csv", d / "drive.odometry.csv");
  }
  auto ds = open_dataset((d / "drive.avi").string());
  ASSERT_EQ(ds->kind(), "video");
  ASSERT_EQ(ds->size(), 5u);
  EXPECT_TRUE(ds->has_odometry());
  Frame f = ds->frame(3);
  EXPECT_EQ(f.left.type(), CV_8UC1);
  EXPECT_EQ(f.left.cols, 64);
  EXPECT_NEAR(f.timestamp, 0.3, 1e-9);
  Frame f1 = ds->frame(1);  // a backwards seek
  EXPECT_EQ(f1.index, 1);
  fs::remove_all(d);
}
