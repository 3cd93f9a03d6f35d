#include "algorithms/hoofr/extractor.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "harness/units/thread_pool.hpp"
#include "harness/util/error.hpp"

namespace adequa::hoofr {

std::vector<int> level_budgets(int nfeatures, double s, int nlevels) {
  std::vector<int> n(std::size_t(nlevels), 0);
  if (nlevels <= 0) return n;
  // hoofr.md §2.3 step 2: a geometric series in 1/s summing to N; each term rounded, the last
  // level takes the remainder.
  const double inv = 1.0 / s;
  const double n0 = nfeatures * (1.0 - inv) / (1.0 - std::pow(inv, nlevels));
  int sum = 0;
  double nl = n0;
  for (int l = 0; l + 1 < nlevels; ++l) {
    n[std::size_t(l)] = int(std::lround(nl));
    sum += n[std::size_t(l)];
    nl *= inv;
  }
  n[std::size_t(nlevels - 1)] = std::max(0, nfeatures - sum);
  return n;
}

const HessianKernels& hessian_kernels() {
  static const HessianKernels k = [] {
    // hoofr.md §2.3 step 5: samples of the Gaussian second derivatives, sigma = 1.2, not
    // renormalised.
    HessianKernels out{};
    const double sg = 1.2, s2 = sg * sg, s4 = s2 * s2;
    for (int v = -3; v <= 3; ++v)
      for (int u = -3; u <= 3; ++u) {
        const double g = std::exp(-(u * u + v * v) / (2 * s2)) / (2 * std::numbers::pi * s2);
        const std::size_t i = std::size_t((v + 3) * 7 + (u + 3));
        out.gxx[i] = float((u * u - s2) / s4 * g);
        out.gyy[i] = float((v * v - s2) / s4 * g);
        out.gxy[i] = float(u * v / s4 * g);
      }
    return out;
  }();
  return k;
}

float hessian_response(const cv::Mat& img, int x, int y) {
  const HessianKernels& k = hessian_kernels();
  float dxx = 0, dyy = 0, dxy = 0;
  for (int v = -3; v <= 3; ++v) {
    const std::uint8_t* row = img.ptr<std::uint8_t>(y + v) + x;
    const float* kxx = &k.gxx[std::size_t((v + 3) * 7)];
    const float* kyy = &k.gyy[std::size_t((v + 3) * 7)];
    const float* kxy = &k.gxy[std::size_t((v + 3) * 7)];
    for (int u = -3; u <= 3; ++u) {
      const float p = row[u];
      dxx += kxx[u + 3] * p;
      dyy += kyy[u + 3] * p;
      dxy += kxy[u + 3] * p;
    }
  }
  // k = 1: a true Hessian determinant (hoofr.md §2.3 step 5).
  return dxx * dyy - dxy * dxy;
}

HoofrExtractor::HoofrExtractor(ExtractorOptions opts, std::vector<int> pairs)
    : opts_(opts), pairs_(std::move(pairs)), pattern_(opts.scale_factor) {
  if (pairs_.size() != std::size_t(kPairs))
    throw InputError("descriptor pair table", std::to_string(pairs_.size()) + " pairs", "256 pairs");
  if (opts_.nlevels < 1 || opts_.nlevels > kScales)
    throw InputError("extractor nlevels", std::to_string(opts_.nlevels), "1..8 (one pattern scale per level)");
  for (int idx : pairs_) {
    if (idx < 0 || idx >= kCandidatePairs)
      throw InputError("descriptor pair table", std::to_string(idx), "pair indices in [0, 1175]");
    auto [a, b] = pair_points(idx);
    pair_a_.push_back(std::uint8_t(a));
    pair_b_.push_back(std::uint8_t(b));
  }
  // Orientation weights (hoofr.md §2.5): round(4096 d / |d|^2) from the scale-0, unrotated
  // pattern in pixels.
  const auto& op = orientation_pairs();
  for (std::size_t m = 0; m < op.size(); ++m) {
    const PatternPoint& a = pattern_.at(0, 0, op[m].first);
    const PatternPoint& b = pattern_.at(0, 0, op[m].second);
    const double dx = double(a.dx) - b.dx, dy = double(a.dy) - b.dy, n2 = dx * dx + dy * dy;
    orient_w_[2 * m] = std::llround(4096.0 * dx / n2);
    orient_w_[2 * m + 1] = std::llround(4096.0 * dy / n2);
  }
  // Exact reciprocals for the box means of §2.4.1: floor(n / d) = (n * m_d) >> 40 with
  // m_d = floor(2^40 / d) + 1 whenever n * d < 2^40 (the error term n * (m_d d - 2^40) / 2^40
  // stays below 1 / d). A box of size sigma spans at most 2 sigma + 2 pixels a side and its sum
  // is at most 255 * area, so n * d <= 255 * area^2 < 2^40 for every area in the table.
  float smax = 0;
  for (int sc = 0; sc < kScales; ++sc)
    for (int p = 0; p < kPoints; ++p) smax = std::max(smax, pattern_.at(sc, 0, p).sigma);
  const std::size_t side = std::size_t(2.0 * double(smax) + 3.0);
  recip_.resize(side * side + 1, 0);
  for (std::size_t d = 1; d < recip_.size(); ++d) recip_[d] = ((std::uint64_t(1) << kRecipShift) / d) + 1;
}

std::vector<cv::Mat> HoofrExtractor::build_pyramid(const cv::Mat& image) const {
  // hoofr.md §2.3 step 1: level l is (round(W/s^l), round(H/s^l)), resized bilinearly from level
  // l-1. The reflect-101 padding of the authors' code only matters within FAST's 3-pixel reach
  // of the border, which edgeThreshold (31) excludes anyway, so no padded copy is kept.
  std::vector<cv::Mat> pyr(std::size_t(opts_.nlevels));
  pyr[0] = image;
  for (int l = 1; l < opts_.nlevels; ++l) {
    const double sc = std::pow(opts_.scale_factor, l);
    cv::Size sz(int(std::lround(image.cols / sc)), int(std::lround(image.rows / sc)));
    cv::resize(pyr[std::size_t(l - 1)], pyr[std::size_t(l)], sz, 0, 0, cv::INTER_LINEAR);
  }
  return pyr;
}

namespace {
// The total order of hoofr.md §2.9: score descending, then y, then x.
struct ByScore {
  bool operator()(const Corner& a, const Corner& b) const {
    if (a.score != b.score) return a.score > b.score;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};
}  // namespace

void keep_best_per_cell(std::vector<Corner>& c, int width, int height, const ExtractorOptions& o) {
  std::sort(c.begin(), c.end(), ByScore{});
  const int e = o.edge_threshold;
  const double cw = double(width - 2 * e) / o.grid_x, ch = double(height - 2 * e) / o.grid_y;
  std::vector<int> count(std::size_t(o.grid_x * o.grid_y), 0);
  std::vector<Corner> kept;
  for (const Corner& k : c) {
    const int cx = std::clamp(int((k.x - e) / cw), 0, o.grid_x - 1);
    const int cy = std::clamp(int((k.y - e) / ch), 0, o.grid_y - 1);
    int& n = count[std::size_t(cy * o.grid_x + cx)];
    if (n < o.per_cell) {
      ++n;
      kept.push_back(k);
    }
  }
  c = std::move(kept);
}

std::vector<Corner> HoofrExtractor::detect_level(const cv::Mat& level, int l, int budget) const {
  std::vector<cv::KeyPoint> fast;
  const int e = opts_.edge_threshold;
  // FAST only where corners are kept: the level minus its edge border, widened by 4 pixels. A
  // corner at distance >= e from the border has its 16-pixel circle (radius 3) and the circles
  // of its 8 non-maximum-suppression neighbours (radius 4) inside that window, and OpenCV's FAST
  // computes every pixel at least 3 from the window's edge, so the corners and scores kept are
  // exactly those of FAST on the whole level; the border strip is simply not computed.
  const int m = 4, ox = std::max(0, e - m), oy = std::max(0, e - m);
  const int ex = std::min(level.cols, level.cols - e + m), ey = std::min(level.rows, level.rows - e + m);
  if (ex - ox > 6 && ey - oy > 6) {
    cv::FAST(level(cv::Rect(ox, oy, ex - ox, ey - oy)), fast, opts_.fast_threshold, true, cv::FastFeatureDetector::TYPE_9_16);
  }
  std::vector<Corner> c;
  c.reserve(fast.size());
  for (const cv::KeyPoint& k : fast) {
    const float x = k.pt.x + float(ox), y = k.pt.y + float(oy);
    if (x < e || y < e || x >= level.cols - e || y >= level.rows - e) continue;
    c.push_back({x, y, k.response, l});
  }
  const bool hess = opts_.score == ScoreType::hessian;
  auto rescore = [&](std::vector<Corner>& v) {
    if (hess)
      for (Corner& k : v) k.score = hessian_response(level, int(k.x), int(k.y));
  };
  if (!opts_.bucketing) {
    // First cut: the best 2n by FAST score; second cut: the best n by R (hoofr.md §2.3 4-6).
    // ByScore is a total order (no two corners of a level share (y, x)), so selecting with
    // nth_element and sorting the selection gives exactly partial_sort's result, in linear time.
    auto best = [](std::vector<Corner>& v, std::size_t n) {
      if (n < v.size()) std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(n), v.end(), ByScore{});
      v.resize(n);
      std::sort(v.begin(), v.end(), ByScore{});
    };
    best(c, std::min(c.size(), std::size_t(2 * std::max(budget, 0))));
    rescore(c);
    best(c, std::min(c.size(), std::size_t(std::max(budget, 0))));
  } else {
    // Bucketing (hoofr.md §2.8): best per_cell by R in each cell of the grid over the level
    // minus its border; no per-level budget.
    rescore(c);
    keep_best_per_cell(c, level.cols, level.rows, opts_);
  }
  // Level-0 coordinates (hoofr.md §2.3 step 7).
  const float sc = float(std::pow(opts_.scale_factor, l));
  for (Corner& k : c) {
    k.x *= sc;
    k.y *= sc;
  }
  return c;
}

std::vector<Corner> HoofrExtractor::detect(const std::vector<cv::Mat>& pyr, ThreadPool* pool) const {
  const std::vector<int> budget = level_budgets(opts_.nfeatures, opts_.scale_factor, opts_.nlevels);
  std::vector<std::vector<Corner>> per(pyr.size());
  auto run = [&](std::size_t b, std::size_t e, int) {
    for (std::size_t l = b; l < e; ++l) per[l] = detect_level(pyr[l], int(l), budget[l]);
  };
  if (pool)
    pool->parallel_for(pyr.size(), run);
  else
    run(0, pyr.size(), 0);
  std::vector<Corner> all;
  for (auto& v : per) all.insert(all.end(), v.begin(), v.end());
  return all;
}

bool HoofrExtractor::inside_border(float x, float y, int scale, int width, int height) const {
  // hoofr.md §2.4 "Border": h_s + 1 <= x <= W - h_s - 2, likewise for y.
  const int h = pattern_.half_size(scale);
  return x >= h + 1 && x <= width - h - 2 && y >= h + 1 && y <= height - h - 2;
}

namespace {
// floor(v) as an int without a libm call: identical to int(std::floor(v)) for |v| < 2^31, which
// every pattern coordinate satisfies.
inline int floor_int(float v) {
  const int t = int(v);
  return t - (v < float(t) ? 1 : 0);
}
}  // namespace

void HoofrExtractor::sample(const cv::Mat& integral, float x, float y, int scale, int o, int* out) const {
  // hoofr.md §2.4.1: the integer mean of a square box read from the integral image. The float
  // expressions are the specification's, evaluated in the same order; the quotient uses the
  // exact reciprocal table (see recip_), which gives the same integer as `sum / area`.
  const int stride = int(integral.step1());
  const int* I = integral.ptr<int>(0);
  const PatternPoint* pts = &pattern_.at(scale, o, 0);
  for (int p = 0; p < kPoints; ++p) {
    const PatternPoint& pt = pts[p];
    const float px = x + pt.dx, py = y + pt.dy, s = pt.sigma;
    const int x0 = floor_int(px - s + 0.5f), x1 = floor_int(px + s + 0.5f);
    const int y0 = floor_int(py - s + 0.5f), y1 = floor_int(py + s + 0.5f);
    const int* r0 = I + y0 * stride;
    const int* r1 = I + (y1 + 1) * stride;
    const int sum = r1[x1 + 1] - r0[x1 + 1] - r1[x0] + r0[x0];
    const std::size_t area = std::size_t((x1 - x0 + 1) * (y1 - y0 + 1));
    out[p] = area < recip_.size() ? int((std::uint64_t(sum) * recip_[area]) >> kRecipShift) : sum / int(area);
  }
}

int HoofrExtractor::orientation(const cv::Mat& integral, float x, float y, int scale) const {
  int I[kPoints];
  sample(integral, x, y, scale, 0, I);
  const auto& op = orientation_pairs();
  std::int64_t ox = 0, oy = 0;
  for (std::size_t m = 0; m < op.size(); ++m) {
    const std::int64_t d = I[op[m].first] - I[op[m].second];
    ox += d * orient_w_[2 * m];
    oy += d * orient_w_[2 * m + 1];
  }
  const double deg = std::atan2(double(oy), double(ox)) * 180.0 / std::numbers::pi;
  // floor, not truncation, so that bin 0 is as wide as the others (hoofr.md §2.5).
  const int bin = int(std::floor(256.0 * deg / 360.0 + 0.5));
  return ((bin % kOrientations) + kOrientations) % kOrientations;
}

void HoofrExtractor::describe(const cv::Mat& integral, const std::vector<Corner>& corners, std::size_t begin,
                              std::size_t end, Keypoint* kps, Descriptor* descs) const {
  int I[kPoints];
  for (std::size_t i = begin; i < end; ++i) {
    const Corner& c = corners[i];
    const int o = orientation(integral, c.x, c.y, c.octave);
    sample(integral, c.x, c.y, c.octave, o, I);
    static_assert(std::endian::native == std::endian::little, "descriptor words are stored little-endian");
    // Branch-free packing (the tests are unpredictable): bit k goes to bit k mod 64 of word k/64,
    // which on a little-endian machine is bit k mod 8 of byte k/8 (hoofr.md §2.6.2).
    std::uint64_t w[4] = {0, 0, 0, 0};
    for (int k = 0; k < kPairs; ++k)
      w[k >> 6] |= std::uint64_t(I[pair_a_[std::size_t(k)]] >= I[pair_b_[std::size_t(k)]]) << (k & 63);
    Descriptor d;
    std::memcpy(d.bits.data(), w, sizeof w);
    kps[i] = Keypoint{c.x, c.y, c.score, std::uint8_t(c.octave), std::uint8_t(o), 0};
    descs[i] = d;
  }
}

void HoofrExtractor::all_tests(const cv::Mat& integral, float x, float y, int scale, int o,
                               std::vector<std::uint8_t>& bits) const {
  int I[kPoints];
  sample(integral, x, y, scale, o, I);
  bits.resize(kCandidatePairs);
  for (int a = 1; a < kPoints; ++a)
    for (int b = 0; b < a; ++b) bits[std::size_t(pair_index(a, b))] = I[a] >= I[b] ? 1 : 0;
}

FeatureSet HoofrExtractor::extract(const cv::Mat& image, ThreadPool* pool) const {
  if (image.empty() || image.type() != CV_8UC1)
    throw InputError("HOOFR extractor input", image.empty() ? "an empty image" : "an image of type " + std::to_string(image.type()),
                     "an 8-bit grey image");
  const std::vector<cv::Mat> pyr = build_pyramid(image);
  std::vector<Corner> corners = detect(pyr, pool);
  std::erase_if(corners, [&](const Corner& c) { return !inside_border(c.x, c.y, c.octave, image.cols, image.rows); });
  cv::Mat integral;
  cv::integral(image, integral, CV_32S);
  FeatureSet f;
  f.width = image.cols;
  f.height = image.rows;
  f.keypoints.resize(corners.size());
  f.descriptors.resize(corners.size());
  // Describe in raster order of the keypoints, so that neighbouring patterns share cache lines
  // of the integral image (1.8 MB at 1241x376, larger than a core's L2), then put every result
  // back at its corner's index: each keypoint is computed independently, so the output is the
  // same as describing in detection order.
  const std::size_t n = corners.size();
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = std::uint32_t(i);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    const Corner &ca = corners[a], &cb = corners[b];
    return ca.y != cb.y ? ca.y < cb.y : (ca.x != cb.x ? ca.x < cb.x : a < b);
  });
  std::vector<Corner> raster(n);
  for (std::size_t i = 0; i < n; ++i) raster[i] = corners[order[i]];
  std::vector<Keypoint> kps(n);
  std::vector<Descriptor> descs(n);
  auto run = [&](std::size_t b, std::size_t e, int) { describe(integral, raster, b, e, kps.data(), descs.data()); };
  if (pool)
    pool->parallel_for(n, run);
  else
    run(0, n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    f.keypoints[order[i]] = kps[i];
    f.descriptors[order[i]] = descs[i];
  }
  return f;
}

}  // namespace adequa::hoofr
