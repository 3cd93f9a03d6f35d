#pragma once
// Shared helpers of the HOOFR tests: synthetic textured images, an in-memory stereo dataset,
// and the paths of the shared KITTI sample.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/features.hpp"
#include "harness/data/dataset.hpp"
#include "harness/util/hash.hpp"

namespace adequa::hoofr::test {

inline std::filesystem::path kitti_sample() { return std::filesystem::path(ADEQUA_SHARED_DATA) / "kitti00-sample"; }
inline bool have_kitti() { return std::filesystem::exists(kitti_sample() / "image_0/000000.png"); }
inline std::filesystem::path opencv_doc(const char* name) { return std::filesystem::path("/usr/share/doc/opencv-doc/examples/data") / name; }

// A grey image of random blobs and rectangles, blurred: plenty of corners at every scale.
inline cv::Mat random_texture(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(128));
  std::uniform_int_distribution<int> X(0, w - 1), Y(0, h - 1), R(3, 25), G(0, 255);
  for (int i = 0; i < w * h / 300; ++i) {
    if (i % 2)
      cv::circle(img, {X(rng), Y(rng)}, R(rng), cv::Scalar(G(rng)), cv::FILLED, cv::LINE_AA);
    else
      cv::rectangle(img, cv::Rect(X(rng), Y(rng), R(rng) * 2, R(rng)), cv::Scalar(G(rng)), cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

// A test image that depends on no standard-library distribution (whose results differ between
// libraries): rectangles and discs placed by a 64-bit LCG (Knuth's MMIX constants), drawn pixel
// by pixel, then OpenCV's fixed-point 8-bit Gaussian blur.
inline cv::Mat pinned_texture(int w, int h, std::uint64_t seed) {
  std::uint64_t s = seed;
  auto next = [&s](int n) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return int((s >> 33) % std::uint64_t(n));
  };
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < w * h / 250; ++i) {
    const int cx = next(w), cy = next(h), r = 3 + next(22), g = next(256);
    const bool disc = i % 2;
    for (int y = std::max(0, cy - r); y <= std::min(h - 1, cy + r); ++y)
      for (int x = std::max(0, cx - 2 * r); x <= std::min(w - 1, cx + 2 * r); ++x)
        if (disc ? (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r : (x >= cx && y >= cy))
          img.at<std::uint8_t>(y, x) = std::uint8_t(g);
  }
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.0);
  return img;
}

// Content hash of a FeatureSet's keypoints and descriptors (the bytes every block exchanges).
inline std::string feature_hash(const FeatureSet& f) {
  std::string bytes(f.size() * (sizeof(Keypoint) + sizeof(Descriptor)), '\0');
  if (f.size()) {
    std::memcpy(bytes.data(), f.keypoints.data(), f.size() * sizeof(Keypoint));
    std::memcpy(bytes.data() + f.size() * sizeof(Keypoint), f.descriptors.data(), f.size() * sizeof(Descriptor));
  }
  return adequa::content_hash(bytes);
}

class MemoryDataset final : public Dataset {
 public:
  std::vector<Frame> frames;
  std::optional<StereoCalibration> calib;
  std::string kind() const override { return "kitti"; }
  std::string path() const override { return "memory-dataset"; }
  std::size_t size() const override { return frames.size(); }
  Frame frame(std::size_t i) const override { return frames.at(i); }
  std::optional<StereoCalibration> calibration() const override { return calib; }
  bool has_ground_truth() const override { return !frames.empty() && frames[0].ground_truth.has_value(); }
};

inline StereoCalibration kitti_calibration() {
  StereoCalibration c;
  c.fx = c.fy = 718.856;
  c.cx = 607.1928;
  c.cy = 185.2157;
  c.baseline = 386.1448 / 718.856;
  return c;
}

}  // namespace adequa::hoofr::test
