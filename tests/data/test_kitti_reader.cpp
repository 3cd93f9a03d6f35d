// The KITTI reader on the real sample (frames 0-5 of sequence 00) and on hand-broken copies.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "harness/data/dataset.hpp"
#include "harness/data/io.hpp"
#include "harness/data/readers.hpp"
#include "harness/util/error.hpp"

namespace fs = std::filesystem;
using namespace adequa;

namespace {
fs::path sample() { return fs::path(ADEQUA_SHARED_DATA) / "kitti00-sample"; }

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_test_data_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A copy of the sample that a test may break.
fs::path copy_sample(const std::string& name) {
  fs::path d = scratch(name);
  fs::copy(sample(), d, fs::copy_options::recursive);
  for (auto& e : fs::recursive_directory_iterator(d)) fs::permissions(e.path(), fs::perms::owner_all, fs::perm_options::add);
  return d;
}
}  // namespace

TEST(KittiReader, RealSample) {
  if (!fs::exists(sample())) GTEST_SKIP() << "no " << sample();
  auto ds = open_dataset(sample().string());
  ASSERT_EQ(ds->kind(), "kitti");
  ASSERT_EQ(ds->size(), 6u);
  ASSERT_TRUE(ds->has_ground_truth());
  auto calib = ds->calibration();
  ASSERT_TRUE(calib.has_value());
  EXPECT_NEAR(calib->fx, 718.856, 1e-9);
  EXPECT_NEAR(calib->cx, 607.1928, 1e-9);
  EXPECT_NEAR(calib->cy, 185.2157, 1e-9);
  EXPECT_NEAR(calib->baseline, 386.1448 / 718.856, 1e-9);
  Frame f0 = ds->frame(0);
  EXPECT_EQ(f0.left.cols, 1241);
  EXPECT_EQ(f0.left.rows, 376);
  EXPECT_EQ(f0.left.type(), CV_8UC1);
  EXPECT_FALSE(f0.right.empty());
  EXPECT_EQ(f0.right.size(), f0.left.size());
  Frame f3 = ds->frame(3);
  EXPECT_TRUE(f3.right.empty()) << "frame 3 has no image_1 in the sample";
  EXPECT_NEAR(f3.timestamp, 3.108615e-01, 1e-9);
  ASSERT_TRUE(f3.ground_truth.has_value());
  EXPECT_NEAR((*f3.ground_truth)(2, 3), 2.574964, 1e-6);
  EXPECT_EQ(ds->meta()["reader"]["right_images"], 1);
}

TEST(KittiReader, TimesCountMismatchIsAnError) {
  if (!fs::exists(sample())) GTEST_SKIP();
  fs::path d = copy_sample("times");
  std::ofstream(d / "times.txt") << "0\n0.1\n";
  try {
    open_dataset(d.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("times.txt"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(KittiReader, MalformedCalibNamesTheLine) {
  if (!fs::exists(sample())) GTEST_SKIP();
  fs::path d = copy_sample("calib");
  std::ofstream(d / "calib.txt") << "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nP1: 1 2 3\n";
  try {
    open_dataset(d.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("calib.txt:2"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(KittiReader, MissingAndCorruptImages) {
  if (!fs::exists(sample())) GTEST_SKIP();
  fs::path d = copy_sample("images");
  fs::remove(d / "image_0" / "000002.png");
  try {
    open_dataset(d.string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000002.png"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
  d = copy_sample("corrupt");
  std::ofstream(d / "image_0" / "000004.png") << "not a png";
  auto ds = open_dataset(d.string());
  EXPECT_NO_THROW(ds->frame(3));
  try {
    ds->frame(4);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000004.png"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(KittiReader, PosesInDevkitLayout) {
  if (!fs::exists(sample())) GTEST_SKIP();
  fs::path root = scratch("devkit");
  fs::path seq = root / "sequences" / "00";
  fs::create_directories(seq);
  fs::copy(sample() / "image_0", seq / "image_0");
  fs::copy_file(sample() / "calib.txt", seq / "calib.txt");
  fs::copy_file(sample() / "times.txt", seq / "times.txt");
  fs::create_directories(root / "poses");
  fs::copy_file(sample() / "poses.txt", root / "poses" / "00.txt");
  auto ds = open_dataset(seq.string());
  EXPECT_TRUE(ds->has_ground_truth());
  EXPECT_TRUE(ds->frame(0).right.empty());
  fs::remove_all(root);
}
