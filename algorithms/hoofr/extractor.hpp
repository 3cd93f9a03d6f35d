#pragma once
// The HOOFR extractor (hoofr.md §2): "Hessian ORB" detection on an 8-level pyramid (FAST-9, then
// re-ranking by a Gaussian Hessian determinant) and the "overlapped FREAK" descriptor (49-point
// retina pattern, orientation from 40 long symmetric pairs, 256 learnt binary tests).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "algorithms/hoofr/features.hpp"
#include "algorithms/hoofr/pattern.hpp"

namespace adequa {
class ThreadPool;
}

namespace adequa::hoofr {

enum class ScoreType { hessian, fast };

struct ExtractorOptions {
  int nfeatures = 2000;      // hoofr.md §2.1: Adequa's KITTI default
  double scale_factor = 1.2;
  int nlevels = 8;
  int edge_threshold = 31;
  int fast_threshold = 20;
  ScoreType score = ScoreType::hessian;
  // Bucketing variant (hoofr.md §2.8): per level, at most per_cell keypoints (best R first) in
  // each cell of a grid_x x grid_y grid over the level minus its edge border, no level budget.
  bool bucketing = false;
  int grid_x = 24, grid_y = 14, per_cell = 10;
};

// Per-level budgets n_l of hoofr.md §2.3 step 2.
std::vector<int> level_budgets(int nfeatures, double scale_factor, int nlevels);

// The 7x7 Gaussian second-derivative kernels (sigma = 1.2) of hoofr.md §2.3 step 5, row-major
// [v+3][u+3], u horizontal.
struct HessianKernels {
  std::array<float, 49> gxx, gyy, gxy;
};
const HessianKernels& hessian_kernels();
// R = Dxx*Dyy - Dxy^2 of the 7x7 window of `img` (CV_8UC1) centred on (x, y).
float hessian_response(const cv::Mat& img, int x, int y);

// A detected corner before description.
struct Corner {
  float x, y;  // level-0 pixels
  float score; // R or FAST score
  int octave;
};

// Bucketing (hoofr.md §2.8) on one level of width x height: sorts by score (then y, x) and keeps
// the best per_cell corners of each cell of the grid over the level minus its edge border.
// Shared by the cpu and opencl extractors.
void keep_best_per_cell(std::vector<Corner>& c, int width, int height, const ExtractorOptions& o);

class HoofrExtractor {
 public:
  // pairs: the 256 pair indices (pair_table.hpp).
  HoofrExtractor(ExtractorOptions opts, std::vector<int> pairs);
  const ExtractorOptions& options() const { return opts_; }
  const RetinaPattern& pattern() const { return pattern_; }

  // Detect and describe. With a pool, pyramid levels and descriptor batches run in parallel;
  // the result is identical to the sequential one. InputError when the image is not 8-bit grey.
  FeatureSet extract(const cv::Mat& image, ThreadPool* pool = nullptr) const;

  // Steps of extract(), exposed for tests and for the finer-grained sub-blocks.
  std::vector<cv::Mat> build_pyramid(const cv::Mat& image) const;
  std::vector<Corner> detect_level(const cv::Mat& level, int l, int budget) const;
  std::vector<Corner> detect(const std::vector<cv::Mat>& pyramid, ThreadPool* pool = nullptr) const;
  // Orientation and descriptor of corners (already inside the pattern border) on the integral
  // image (CV_32S, (W+1)x(H+1)) of the level-0 image.
  void describe(const cv::Mat& integral, const std::vector<Corner>& corners, std::size_t begin,
                std::size_t end, Keypoint* kps, Descriptor* descs) const;
  // Orientation bin (hoofr.md §2.5) and raw descriptor bits for every one of the 1176 candidate
  // pairs (pair learning, hoofr.md §2.6.3 step 2).
  int orientation(const cv::Mat& integral, float x, float y, int scale) const;
  void all_tests(const cv::Mat& integral, float x, float y, int scale, int angle_bin,
                 std::vector<std::uint8_t>& bits1176) const;
  // True when the scaled pattern of a keypoint at (x, y) fits the image (hoofr.md §2.4 border).
  bool inside_border(float x, float y, int scale, int width, int height) const;

 private:
  void sample(const cv::Mat& integral, float x, float y, int scale, int angle_bin, int* out49) const;
  ExtractorOptions opts_;
  std::vector<int> pairs_;       // 256 indices into the 1176 candidates
  std::vector<std::uint8_t> pair_a_, pair_b_;
  RetinaPattern pattern_;
  std::array<std::int64_t, 80> orient_w_{};  // (wx, wy) per orientation pair, fixed point x4096
  static constexpr int kRecipShift = 40;
  std::vector<std::uint64_t> recip_;  // exact reciprocals of the box areas (extractor.cpp)
};

}  // namespace adequa::hoofr
