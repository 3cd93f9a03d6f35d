#pragma once
// One Dataset interface over every input the algorithms read: KITTI odometry folders, panoramic
// images + odometry CSV (RatSLAM), a video file + odometry CSV, and the synthetic worlds the
// harness renders. Frames come in order, each with its image(s), timestamp, odometry and ground
// truth when the dataset has them.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "harness/util/json.hpp"

namespace adequa {

struct Odometry {
  double v = 0;      // translational velocity, m/s
  double omega = 0;  // rotational velocity, rad/s
};

struct StereoCalibration {
  Eigen::Matrix<double, 3, 4> P0 = Eigen::Matrix<double, 3, 4>::Zero(), P1 = Eigen::Matrix<double, 3, 4>::Zero();
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double baseline = 0;  // metres, from P1(0,3) = -fx * baseline
};

struct Frame {
  std::int64_t index = 0;
  double timestamp = 0;  // seconds
  cv::Mat left;          // CV_8UC1 grey (or the panorama); CV_8UC3 only for colour video
  cv::Mat right;         // empty when the frame has no right image
  std::optional<Odometry> odometry;
  // Ground truth: camera-to-world pose, 3x4 row-major as in KITTI poses (for panoramic datasets
  // the planar pose x, y, yaw embedded with z = 0).
  std::optional<Eigen::Matrix<double, 3, 4>> ground_truth;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual std::string kind() const = 0;  // "kitti", "panoramic", "video"
  virtual std::string path() const = 0;
  virtual std::size_t size() const = 0;
  // Loads frame i (images decoded); InputError naming the file when an image is missing or
  // unreadable or its size differs from the first frame's.
  virtual Frame frame(std::size_t i) const = 0;
  virtual std::optional<StereoCalibration> calibration() const { return std::nullopt; }
  virtual bool has_ground_truth() const { return false; }
  virtual bool has_odometry() const { return false; }
  // meta.json of rendered datasets (seed, world, rig, laps, revisits), or what is known.
  virtual json meta() const { return json::object(); }
};

// Opens a dataset folder (or video file), detecting its format; InputError when the path is
// missing or holds no known layout.
std::unique_ptr<Dataset> open_dataset(const std::string& path);

}  // namespace adequa
