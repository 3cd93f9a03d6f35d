#pragma once
// Shared helpers of the HOOFR tests: synthetic textured images, an in-memory stereo dataset,
// and the paths of the shared KITTI sample.
#include <filesystem>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "harness/data/dataset.hpp"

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
