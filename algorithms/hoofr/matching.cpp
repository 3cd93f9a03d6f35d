#include "algorithms/hoofr/matching.hpp"

#include <algorithm>
#include <cmath>

#include "harness/units/thread_pool.hpp"

namespace adequa::hoofr {

namespace {
void for_rows(ThreadPool* pool, std::size_t n, const std::function<void(std::size_t, std::size_t, int)>& fn) {
  if (pool)
    pool->parallel_for(n, fn);
  else
    fn(0, n, 0);
}
}  // namespace

std::vector<Match> match_bruteforce(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train,
                                    const MatchOptions& opts, ThreadPool* pool) {
  std::vector<Match> all(query.size());
  for_rows(pool, query.size(), [&](std::size_t b, std::size_t e, int) {
    for (std::size_t q = b; q < e; ++q) {
      Match m;
      m.query = int(q);
      for (std::size_t t = 0; t < train.size(); ++t) {
        const int d = hamming(query[q], train[t]);
        if (d < m.distance) {
          m.second = m.distance;
          m.distance = d;
          m.train = int(t);
        } else if (d < m.second) {
          m.second = d;
        }
      }
      all[q] = m;
    }
  });
  std::vector<Match> out;
  for (const Match& m : all)
    if (passes(m, opts)) out.push_back(m);
  return out;
}

FeatureGrid::FeatureGrid(const std::vector<Keypoint>& kps, int width, int height, int cell)
    : cell_(std::max(1, cell)), cols_(std::max(1, (width + cell_ - 1) / cell_)), rows_(std::max(1, (height + cell_ - 1) / cell_)) {
  cells_.resize(std::size_t(cols_ * rows_));
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const int cx = std::clamp(int(kps[i].x) / cell_, 0, cols_ - 1), cy = std::clamp(int(kps[i].y) / cell_, 0, rows_ - 1);
    cells_[std::size_t(cy * cols_ + cx)].push_back(int(i));
  }
}

void FeatureGrid::around(float x, float y, std::vector<int>& out) const {
  out.clear();
  if (!(x >= 0) || !(y >= 0)) return;  // also rejects NaN
  const int cx = int(x) / cell_, cy = int(y) / cell_;
  if (cx >= cols_ + 1 || cy >= rows_ + 1) return;
  for (int yy = std::max(0, cy - 1); yy <= std::min(rows_ - 1, cy + 1); ++yy)
    for (int xx = std::max(0, cx - 1); xx <= std::min(cols_ - 1, cx + 1); ++xx) {
      const auto& c = cells_[std::size_t(yy * cols_ + xx)];
      out.insert(out.end(), c.begin(), c.end());
    }
  std::sort(out.begin(), out.end());
}

std::vector<Match> match_grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions,
                              const FeatureSet& train, const FeatureGrid& grid, const MatchOptions& opts, ThreadPool* pool) {
  std::vector<Match> all(query.size());
  for_rows(pool, query.size(), [&](std::size_t b, std::size_t e, int) {
    std::vector<int> cand;
    for (std::size_t q = b; q < e; ++q) {
      Match m;
      m.query = int(q);
      grid.around(positions[q].x, positions[q].y, cand);
      for (int t : cand) {
        const int d = hamming(query[q], train.descriptors[std::size_t(t)]);
        if (d < m.distance) {
          m.second = m.distance;
          m.distance = d;
          m.train = t;
        } else if (d < m.second) {
          m.second = d;
        }
      }
      all[q] = m;
    }
  });
  // One query per train keypoint: keep the smallest distance (then the lower query index).
  std::vector<int> owner(train.size(), -1);
  for (const Match& m : all) {
    if (!passes(m, opts)) continue;
    int& o = owner[std::size_t(m.train)];
    if (o < 0 || m.distance < all[std::size_t(o)].distance) o = m.query;
  }
  std::vector<Match> out;
  for (const Match& m : all)
    if (passes(m, opts) && owner[std::size_t(m.train)] == m.query) out.push_back(m);
  return out;
}

namespace {
// Sum of absolute differences of (2h+1)^2 patches centred on (xl, y) in L and (xr, y) in R.
long sad(const cv::Mat& L, const cv::Mat& R, int xl, int xr, int y, int h) {
  long s = 0;
  for (int v = -h; v <= h; ++v) {
    const std::uint8_t* a = L.ptr<std::uint8_t>(y + v) + xl;
    const std::uint8_t* b = R.ptr<std::uint8_t>(y + v) + xr;
    for (int u = -h; u <= h; ++u) s += std::abs(int(a[u]) - int(b[u]));
  }
  return s;
}
}  // namespace

std::vector<StereoMatch> match_stereo(const FeatureSet& left, const FeatureSet& right, const cv::Mat& left_img,
                                      const cv::Mat& right_img, double fx, const StereoOptions& opts, ThreadPool* pool) {
  // Right keypoints indexed by integer row, so that each left keypoint scans only its band.
  const int H = std::max(1, right.height);
  std::vector<std::vector<int>> rows(static_cast<std::size_t>(H));
  for (std::size_t i = 0; i < right.size(); ++i) {
    const int r = std::clamp(int(std::lround(right.keypoints[i].y)), 0, H - 1);
    rows[std::size_t(r)].push_back(int(i));
  }
  const double max_d = opts.max_disparity > 0 ? opts.max_disparity : fx;
  std::vector<StereoMatch> all(left.size());
  for_rows(pool, left.size(), [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      const Keypoint& kl = left.keypoints[i];
      const double band = opts.row_band * std::pow(1.2, kl.octave);
      const int r0 = std::max(0, int(std::floor(kl.y - band))), r1 = std::min(H - 1, int(std::ceil(kl.y + band)));
      StereoMatch best;
      best.left = int(i);
      for (int r = r0; r <= r1; ++r)
        for (int j : rows[std::size_t(r)]) {
          const Keypoint& kr = right.keypoints[std::size_t(j)];
          if (std::abs(kr.y - kl.y) > band || std::abs(int(kr.octave) - int(kl.octave)) > 1) continue;
          const double d = kl.x - kr.x;
          if (d < opts.min_disparity || d > max_d) continue;
          const int dist = hamming(left.descriptors[i], right.descriptors[std::size_t(j)]);
          if (dist < best.distance || (dist == best.distance && j < best.right)) {
            best.distance = dist;
            best.right = j;
            best.disparity = float(d);
          }
        }
      if (best.right >= 0 && best.distance <= opts.max_distance && opts.subpixel && !left_img.empty() && !right_img.empty()) {
        // ORB-SLAM2's refinement idea: SAD along the row around the matched position, then a
        // parabola through the minimum and its neighbours.
        const int h = opts.patch, s = opts.search;
        const int xl = int(std::lround(kl.x)), y = int(std::lround(kl.y));
        const int xr0 = int(std::lround(right.keypoints[std::size_t(best.right)].x));
        if (y - h >= 0 && y + h < left_img.rows && xl - h >= 0 && xl + h < left_img.cols && xr0 - s - 1 - h >= 0 &&
            xr0 + s + 1 + h < right_img.cols) {
          long cost[64];
          int bi = 0;
          for (int k = -s - 1; k <= s + 1; ++k) cost[k + s + 1] = sad(left_img, right_img, xl, xr0 + k, y, h);
          long bc = cost[1];
          bi = 1;
          for (int k = 1; k <= 2 * s + 1; ++k)
            if (cost[k] < bc) {
              bc = cost[k];
              bi = k;
            }
          const double c0 = double(cost[bi - 1]), c1 = double(cost[bi]), c2 = double(cost[bi + 1]);
          const double den = 2.0 * (c0 + c2 - 2.0 * c1);
          double delta = den > 0 ? (c0 - c2) / den : 0.0;
          if (std::abs(delta) <= 1.0) {
            const double xr = xr0 + (bi - s - 1) + delta;
            const double d = double(xl) - xr;
            if (d >= opts.min_disparity && d <= max_d) best.disparity = float(d);
          }
        }
      }
      all[i] = best;
    }
  });
  std::vector<StereoMatch> out;
  for (const StereoMatch& m : all)
    if (m.right >= 0 && m.distance <= opts.max_distance) out.push_back(m);
  return out;
}

}  // namespace adequa::hoofr
