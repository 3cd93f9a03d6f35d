#pragma once
// Descriptor matching (hoofr.md §2.7, §3.5): brute-force Hamming with the ratio test, the
// FPGA matcher's grid-restricted search, and stereo matching along rows with sub-pixel
// refinement. Every search returns its matches in query order, so pooled and scalar runs agree.
#include <vector>

#include <opencv2/core.hpp>

#include "algorithms/hoofr/features.hpp"

namespace adequa {
class ThreadPool;
}

namespace adequa::hoofr {

struct Match {
  int query = -1, train = -1;
  int distance = 256;
  int second = 256;  // second-best distance (ratio test)
};

struct MatchOptions {
  int max_distance = 75;  // hoofr.md §2.7 project defaults
  double ratio = 0.8;
};

// Ratio test of §2.7: d1 <= max_distance and d1 <= ratio * d2.
inline bool passes(const Match& m, const MatchOptions& o) {
  return m.train >= 0 && m.distance <= o.max_distance && m.distance <= o.ratio * m.second;
}

// Best and second-best train descriptor of each query; only matches passing the ratio test.
std::vector<Match> match_bruteforce(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train,
                                    const MatchOptions& opts, ThreadPool* pool = nullptr);

// Keypoints binned into cells of cell x cell pixels over a width x height image.
class FeatureGrid {
 public:
  FeatureGrid(const std::vector<Keypoint>& kps, int width, int height, int cell);
  // Indices of the keypoints in the 3x3 cells around (x, y), in ascending index order.
  void around(float x, float y, std::vector<int>& out) const;
  int cols() const { return cols_; }
  int rows() const { return rows_; }

 private:
  int cell_, cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

// Grid-restricted search: query i, expected near positions[i], is compared only with train
// keypoints in the 3x3 cells around it; at most one query per train keypoint (the closest one
// wins, ties to the lower query index). Matches pass the ratio test.
std::vector<Match> match_grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions,
                              const FeatureSet& train, const FeatureGrid& grid, const MatchOptions& opts,
                              ThreadPool* pool = nullptr);

struct StereoOptions {
  int max_distance = 75;      // hoofr.md §3.5 step 1
  double row_band = 2.0;      // |yR - yL| <= row_band * 1.2^octave
  double max_disparity = 0;   // 0: fx (depth >= baseline)
  double min_disparity = 0.5; // below it depth is unreliable
  bool subpixel = true;
  int patch = 5;              // SAD half-window (pixels, level 0)
  int search = 2;             // SAD search +- pixels along the row
};

struct StereoMatch {
  int left = -1, right = -1;
  float disparity = 0;
  int distance = 256;
};

// Stereo matching along rows (hoofr.md §3.5 step 1). left_img and right_img (CV_8UC1, may be
// empty to skip refinement) are used for the SAD + parabola sub-pixel step.
std::vector<StereoMatch> match_stereo(const FeatureSet& left, const FeatureSet& right, const cv::Mat& left_img,
                                      const cv::Mat& right_img, double fx, const StereoOptions& opts,
                                      ThreadPool* pool = nullptr);

}  // namespace adequa::hoofr
