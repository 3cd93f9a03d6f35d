#pragma once
// The standard detector/descriptor comparison on an image pair related by a homography (the
// Oxford affine-region protocol, point-distance form): repeatability, matching score and
// precision, for HOOFR and ORB side by side (`adequa features eval`).
#include <filesystem>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/matching.hpp"
#include "harness/util/json.hpp"

namespace adequa::hoofr {

struct FeatureEvalOptions {
  double tolerance_px = 2.5;  // a keypoint corresponds when H maps it within this distance
  MatchOptions match;
};

struct FeatureEvalResult {
  std::string extractor;
  std::size_t keypoints1 = 0, keypoints2 = 0, common1 = 0, common2 = 0;  // all and in the shared view
  std::size_t correspondences = 0, matches = 0, correct = 0;
  double repeatability = 0, matching_score = 0, precision = 0;
  json to_json() const;
};

// Reads a 3x3 matrix written as 9 numbers in text (the Oxford benchmark's H1toNp files), or an
// OpenCV FileStorage XML/YAML holding one matrix; InputError naming the file otherwise.
Eigen::Matrix3d read_homography(const std::filesystem::path& path);

FeatureEvalResult evaluate_features(const std::string& extractor, const cv::Mat& img1, const cv::Mat& img2, const Eigen::Matrix3d& H,
                                    const ExtractorOptions& opts, const std::vector<int>& pairs, const FeatureEvalOptions& eo = {});

}  // namespace adequa::hoofr
