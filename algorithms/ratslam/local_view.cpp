#include "algorithms/ratslam/local_view.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace adequa::ratslam {

void TemplateStore::add(const float* view, float mean) {
  pixels.insert(pixels.end(), view, view + std::size_t(X) * Y);
  means.push_back(mean);
  for (int y = 0; y < Y; ++y) {
    float r = 0;
    for (int x = 0; x < X; ++x) r += view[y * X + x];
    row_sums.push_back(r);
  }
}

float sad(const float* a, const float* b, int n) {
  // Lane k accumulates the elements i with i % 8 == k; the lanes are then summed in a fixed tree.
  alignas(16) float l[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
#ifdef __SSE2__
  const __m128 mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  __m128 acc0 = _mm_setzero_ps(), acc1 = _mm_setzero_ps();
  for (; i + 8 <= n; i += 8) {
    acc0 = _mm_add_ps(acc0, _mm_and_ps(_mm_sub_ps(_mm_loadu_ps(a + i), _mm_loadu_ps(b + i)), mask));
    acc1 = _mm_add_ps(acc1, _mm_and_ps(_mm_sub_ps(_mm_loadu_ps(a + i + 4), _mm_loadu_ps(b + i + 4)), mask));
  }
  if (i + 4 <= n) {
    acc0 = _mm_add_ps(acc0, _mm_and_ps(_mm_sub_ps(_mm_loadu_ps(a + i), _mm_loadu_ps(b + i)), mask));
    i += 4;
  }
  _mm_store_ps(l, acc0);
  _mm_store_ps(l + 4, acc1);
#else
  for (; i + 8 <= n; i += 8)
    for (int k = 0; k < 8; ++k) l[k] += std::fabs(a[i + k] - b[i + k]);
  if (i + 4 <= n) {
    for (int k = 0; k < 4; ++k) l[k] += std::fabs(a[i + k] - b[i + k]);
    i += 4;
  }
#endif
  for (; i < n; ++i) l[i & 7] += std::fabs(a[i] - b[i]);
  return ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]));
}


LocalView::LocalView(const LocalViewParams& p, Behaviour b) : p_(p), b_(b) {
  store_.X = p.template_x;
  store_.Y = p.template_y;
}

static double clamp01(double v) { return std::min(1.0, std::max(0.0, v)); }

void LocalView::patch_normalise(std::vector<double>& v) const {
  const int X = p_.template_x, Y = p_.template_y, r = p_.patch_normalise;
  const std::vector<double> src = v;  // §2.1.5: statistics from a copy of V
  const double n = double((2 * r + 1) * (2 * r + 1));
  for (int y = 0; y < Y; ++y)
    for (int x = 0; x < X; ++x) {
      double sum = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx)
          sum += src[std::clamp(y + dy, 0, Y - 1) * X + std::clamp(x + dx, 0, X - 1)];
      const double m = sum / n;
      double ss = 0;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          double d = src[std::clamp(y + dy, 0, Y - 1) * X + std::clamp(x + dx, 0, X - 1)] - m;
          ss += d * d;
        }
      const double s = std::sqrt(ss / n);
      double out;
      if (s < p_.min_patch_std) {
        out = 0.5;
      } else if (b_.flat_patch_is_one() ? s == 0 : s < 1e-9) {
        // A flat patch: the reference divides 0 by 0 and its clamp maps the NaN to 1 (§8.14).
        // The fixed behaviour treats it (and a deviation that is only rounding noise, which the
        // reference turns into an arbitrary z-score) like a patch below the minimum deviation.
        out = b_.flat_patch_is_one() ? 1.0 : 0.5;
      } else {
        out = clamp01(((src[y * X + x] - m) / s + 3.0) / 6.0);
      }
      v[y * X + x] = out;
    }
}

double LocalView::preprocess(const std::uint8_t* grey, int width, int height, std::size_t stride, float* view) const {
  const int X = p_.template_x, Y = p_.template_y;
  const int x0 = p_.crop_x_min, x1 = p_.crop_x_max < 0 ? width : p_.crop_x_max;
  const int y0 = p_.crop_y_min, y1 = p_.crop_y_max < 0 ? height : p_.crop_y_max;
  const int bx = (x1 - x0) / X, by = (y1 - y0) / Y;  // remainders ignored (§2.1.2)
  std::vector<double> v(std::size_t(X) * Y, 0.0);
  const double scale = 1.0 / (255.0 * bx * by);
  for (int vy = 0; vy < Y; ++vy)
    for (int py = y0 + vy * by; py < y0 + (vy + 1) * by; ++py) {
      const std::uint8_t* row = grey + std::size_t(py) * stride;
      for (int u = 0; u < X; ++u) {
        unsigned s = 0;
        for (int px = x0 + u * bx; px < x0 + (u + 1) * bx; ++px) s += row[px];
        v[vy * X + u] += s;
      }
    }
  for (double& e : v) e *= scale;
  if (p_.global_normalisation > 0) {
    double mean = 0;
    for (double e : v) mean += e;
    mean /= double(v.size());
    if (mean > 0)
      for (double& e : v) e = clamp01(e * p_.global_normalisation / mean);
  }
  if (p_.patch_normalise > 0) patch_normalise(v);
  double mu = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    view[i] = float(v[i]);
    mu += v[i];
  }
  return mu / double(v.size());
}

void LocalView::search(const float* vdup, double mean, std::size_t begin, std::size_t end, TemplateMatch& best,
                       float& best_sum) const {
  const int X = p_.template_x, Y = p_.template_y;
  const double prefilter = p_.match_threshold + 0.005;  // §2.2 (hard-coded slack)
  if (p_.panoramic) {
    // A circular shift keeps every row sum, so Σ_y |Σ_x V'(x, y) − Σ_x T_n(x, y)| is a lower bound
    // of D_n(o) for every o: a template whose bound exceeds the best sum cannot win and is skipped
    // whole. The margin covers float rounding, so the answer is exactly the plain search's.
    std::vector<float> vrow(std::size_t(Y), 0.0f);
    for (int y = 0; y < Y; ++y)
      for (int x = 0; x < X; ++x) vrow[std::size_t(y)] += vdup[std::size_t(y) * 2 * X + x];
    for (std::size_t n = begin; n < end; ++n) {
      if (std::fabs(mean - store_.means[n]) > prefilter) continue;
      const float* rs = store_.row_sums.data() + n * std::size_t(Y);
      float lb = 0;
      for (int y = 0; y < Y; ++y) lb += std::fabs(vrow[std::size_t(y)] - rs[y]);
      if (lb > best_sum * 1.0001f + 1e-3f) continue;
      const float* t = store_.data(n);
      for (int o = 0; o < X; o += p_.step_match) {
        // D_n(o) = Σ_y Σ_x |V'(x, y) − T_n((x + o) mod X, y)|, written over the template's x' = x + o:
        // the view column is (x' − o) mod X, i.e. the duplicated view's window starting at X − o.
        float partial = 0;
        bool abandoned = false;
        for (int y = 0; y < Y; ++y) {
          partial += sad(vdup + std::size_t(y) * 2 * X + (X - o), t + std::size_t(y) * X, X);
          if (partial > best_sum) {
            abandoned = true;
            break;
          }
        }
        if (!abandoned && partial < best_sum) {  // strictly smaller: ties keep the lower id and offset
          best_sum = partial;
          best.id = std::int64_t(n);
          best.offset = o;
        }
      }
    }
  } else {
    const int S = p_.shift_match, W = X - 2 * S;
    for (std::size_t n = begin; n < end; ++n) {
      if (std::fabs(mean - store_.means[n]) > prefilter) continue;
      const float* t = store_.data(n);
      for (int o = 0; o <= 2 * S; o += p_.step_match) {
        float partial = 0;
        bool abandoned = false;
        for (int y = 0; y < Y; ++y) {
          // D_n(o) = Σ_y Σ_{x<X−2S} |V'(S + x, y) − T_n(o + x, y)|
          partial += sad(vdup + std::size_t(y) * 2 * X + S, t + std::size_t(y) * X + o, W);
          if (partial > best_sum) {
            abandoned = true;
            break;
          }
        }
        if (!abandoned && partial < best_sum) {
          best_sum = partial;
          best.id = std::int64_t(n);
          best.offset = o;
        }
      }
    }
  }
}

TemplateMatch LocalView::compare(const float* view, double mean, ThreadPool* pool) const {
  const int X = p_.template_x, Y = p_.template_y;
  std::vector<float> vdup(std::size_t(2) * X * Y);
  for (int y = 0; y < Y; ++y)
    for (int x = 0; x < 2 * X; ++x) vdup[std::size_t(y) * 2 * X + x] = view[y * X + (x % X)];
  TemplateMatch best;
  float best_sum = std::numeric_limits<float>::infinity();
  const std::size_t n = store_.size();
  if (!pool || pool->size() <= 1 || n < 2) {
    search(vdup.data(), mean, 0, n, best, best_sum);
  } else {
    // Each chunk keeps its own bound, so it prunes less but finds its exact best; merging the
    // chunks in id order with a strict < gives the scalar search's answer, ties included.
    std::vector<TemplateMatch> part(std::size_t(pool->size()));
    std::vector<float> part_sum(part.size(), std::numeric_limits<float>::infinity());
    pool->parallel_for(n, [&](std::size_t b, std::size_t e, int chunk) { search(vdup.data(), mean, b, e, part[chunk], part_sum[chunk]); });
    for (std::size_t c = 0; c < part.size(); ++c)
      if (part[c].id >= 0 && part_sum[c] < best_sum) {
        best_sum = part_sum[c];
        best = part[c];
      }
  }
  if (best.id >= 0) {
    const double area = p_.panoramic ? double(X) * Y : double(X - 2 * p_.shift_match) * Y;
    best.error = double(best_sum) / area;
    if (p_.panoramic) {
      best.rel_rad = 2 * std::numbers::pi * best.offset / X;
      if (best.rel_rad > std::numbers::pi) best.rel_rad -= 2 * std::numbers::pi;
    }
  }
  return best;
}

ViewResult LocalView::process(const float* view, double mean, ThreadPool* pool) {
  TemplateMatch m = compare(view, mean, pool);
  ViewResult r;
  r.error = m.error;
  if (m.id >= 0 && m.error <= p_.match_threshold) {
    r.vt = std::uint32_t(m.id);
    r.rel_rad = m.rel_rad;
  } else {
    r.vt = std::uint32_t(store_.size());
    r.learnt = true;
    store_.add(view, float(mean));
  }
  return r;
}

}  // namespace adequa::ratslam
