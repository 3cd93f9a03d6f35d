#include "algorithms/ratslam/local_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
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

namespace {

// GCC/Clang vector extensions: element-wise arithmetic, lowered to two SSE operations by the
// default clone and to one AVX operation by the avx2 clone, with the same lanes either way.
typedef float v8f __attribute__((vector_size(32)));
typedef int v8i __attribute__((vector_size(32)));

// sad() with its exact lane order and reduction tree (lane k sums the elements i ≡ k mod 8 in
// increasing i; then ((l0 + l4) + (l1 + l5)) + ((l2 + l6) + (l3 + l7))), so the sums are bit
// for bit those of sad() whatever the instruction set.
typedef float v4f __attribute__((vector_size(16)));
inline float row_sad(const float* a, const float* b, int n) {
  const v8i mask = {0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff, 0x7fffffff};
  v8f acc = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f x, y;
    std::memcpy(&x, a + i, sizeof x);
    std::memcpy(&y, b + i, sizeof y);
    acc += (v8f)((v8i)(x - y) & mask);
  }
  if (i + 4 <= n) {
    // Four more into lanes 0–3 (lanes 4–7 add +0, which leaves their non-negative sums as they are).
    v4f x, y;
    std::memcpy(&x, a + i, sizeof x);
    std::memcpy(&y, b + i, sizeof y);
    const v4f d = x - y, z = {0, 0, 0, 0};
    acc += (v8f)((v8i)__builtin_shufflevector(d, z, 0, 1, 2, 3, 4, 5, 6, 7) & mask);
    i += 4;
  }
  if (i < n) {  // a ragged end: one element at a time into its lane
    float l[8];
    std::memcpy(l, &acc, sizeof l);
    for (; i < n; ++i) l[i & 7] += std::fabs(a[i] - b[i]);
    return ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]));
  }
  const v4f lo = __builtin_shufflevector(acc, acc, 0, 1, 2, 3), hi = __builtin_shufflevector(acc, acc, 4, 5, 6, 7);
  const v4f s4 = lo + hi;                                             // l0+l4, l1+l5, l2+l6, l3+l7
  const v4f t = s4 + __builtin_shufflevector(s4, s4, 1, 0, 3, 2);    // (s0+s1), ·, (s2+s3), ·
  return t[0] + t[2];
}

struct SearchInput {
  const float* vdup;      // [Y][2X], the view duplicated along x
  const float* vrow;      // [Y], row sums of the view (panoramic lower bound)
  const TemplateStore* store;
  int X, Y;
  bool panoramic;
  int S, step;            // non-panoramic half-shift, shift step
  double mean, prefilter;
};

// Scratch per thread: partial sums and the live offsets of one template (no allocation per frame
// once grown).
struct SearchScratch {
  std::vector<float> partial;
  std::vector<int> live;
};
SearchScratch& search_scratch(std::size_t offsets) {
  thread_local SearchScratch s;
  if (s.partial.size() < offsets) {
    s.partial.resize(offsets);
    s.live.resize(offsets);
  }
  return s;
}

// The exact branch-and-bound of §2.2 over templates [begin, end). Every (template, offset) sum is
// computed exactly as the plain search computes it (rows in order, each row by row_sad), and the
// best is replaced only by a strictly smaller completed sum, templates in id order and offsets in
// increasing order — so ties keep the lower id and offset. What differs is only which hopeless
// candidates are given up early: all offsets of a template advance row by row together
// (independent sums, which the processor overlaps), and an offset is dropped once its partial
// sum exceeds the best completed sum of earlier templates. Since the rest of its rows only add
// non-negative terms, a dropped candidate could never have been chosen, so the answer is the
// plain search's.
__attribute__((target_clones("avx2", "default")))
void search_range(const SearchInput& in, std::size_t begin, std::size_t end, std::int64_t& best_id, int& best_offset,
                  float& best_sum) {
  const int X = in.X, Y = in.Y;
  const std::size_t XY = std::size_t(X) * Y;
  const int W = in.panoramic ? X : X - 2 * in.S;
  const int n_off = in.panoramic ? (X + in.step - 1) / in.step : 2 * in.S / in.step + 1;
  SearchScratch& sc = search_scratch(std::size_t(n_off));
  float* partial = sc.partial.data();
  int* live = sc.live.data();
  const TemplateStore& st = *in.store;
  for (std::size_t n = begin; n < end; ++n) {
    if (std::fabs(in.mean - st.means[n]) > in.prefilter) continue;
    if (in.panoramic) {
      // A circular shift keeps every row sum, so Σ_y |Σ_x V'(x, y) − Σ_x T_n(x, y)| is a lower
      // bound of D_n(o) for every o: a template whose bound exceeds the best sum cannot win. The
      // margin covers float rounding, so the answer is exactly the plain search's.
      const float* rs = st.row_sums.data() + n * std::size_t(Y);
      float lb = 0;
      for (int y = 0; y < Y; ++y) lb += std::fabs(in.vrow[y] - rs[y]);
      if (lb > best_sum * 1.0001f + 1e-3f) continue;
    }
    const float* t = st.pixels.data() + n * XY;
    int n_live = n_off;
    for (int k = 0; k < n_off; ++k) {
      partial[k] = 0;
      live[k] = k;
    }
    for (int y = 0; y < Y && n_live > 0; ++y) {
      const float* vr = in.vdup + std::size_t(y) * 2 * X;
      const float* tr = t + std::size_t(y) * X;
      if (in.panoramic) {
        // D_n(o) = Σ_y Σ_x |V'(x, y) − T_n((x + o) mod X, y)|, written over the template's
        // x' = x + o: the view column is (x' − o) mod X, the duplicated view's window at X − o.
        for (int j = 0; j < n_live; ++j) {
          const int k = live[j];
          partial[k] += row_sad(vr + (X - k * in.step), tr, W);
        }
      } else {
        // D_n(o) = Σ_y Σ_{x<X−2S} |V'(S + x, y) − T_n(o + x, y)|
        for (int j = 0; j < n_live; ++j) {
          const int k = live[j];
          partial[k] += row_sad(vr + in.S, tr + k * in.step, W);
        }
      }
      int m = 0;
      for (int j = 0; j < n_live; ++j)
        if (!(partial[live[j]] > best_sum)) live[m++] = live[j];
      n_live = m;
    }
    for (int j = 0; j < n_live; ++j) {
      const int k = live[j];
      if (partial[k] < best_sum) {  // strictly smaller: ties keep the lower id and offset
        best_sum = partial[k];
        best_id = std::int64_t(n);
        best_offset = k * in.step;
      }
    }
  }
}

}  // namespace

void LocalView::search(const float* vdup, double mean, std::size_t begin, std::size_t end, TemplateMatch& best,
                       float& best_sum) const {
  const int X = p_.template_x, Y = p_.template_y;
  float vrow[256];  // the view's row sums (Y is at most a few tens; checked below)
  std::vector<float> vrow_big;
  float* vr = vrow;
  if (Y > 256) {
    vrow_big.resize(std::size_t(Y));
    vr = vrow_big.data();
  }
  for (int y = 0; y < Y; ++y) {
    float r = 0;
    for (int x = 0; x < X; ++x) r += vdup[std::size_t(y) * 2 * X + x];
    vr[y] = r;
  }
  SearchInput in{vdup, vr, &store_, X, Y, p_.panoramic, p_.shift_match, p_.step_match, mean,
                 p_.match_threshold + 0.005};  // §2.2 prefilter (hard-coded slack)
  search_range(in, begin, end, best.id, best.offset, best_sum);
}

TemplateMatch LocalView::compare(const float* view, double mean, ThreadPool* pool) const {
  const int X = p_.template_x, Y = p_.template_y;
  thread_local std::vector<float> vdup;  // scratch: no allocation per frame once grown
  vdup.resize(std::size_t(2) * X * Y);
  for (int y = 0; y < Y; ++y)
    for (int x = 0; x < 2 * X; ++x) vdup[std::size_t(y) * 2 * X + x] = view[y * X + (x % X)];
  const float* vd = vdup.data();  // (a thread_local named in the lambda would be the pool thread's own)
  TemplateMatch best;
  float best_sum = std::numeric_limits<float>::infinity();
  const std::size_t n = store_.size();
  if (!pool || pool->size() <= 1 || n < 2) {
    search(vd, mean, 0, n, best, best_sum);
  } else {
    // Each chunk keeps its own bound, so it prunes less but finds its exact best; merging the
    // chunks in id order with a strict < gives the scalar search's answer, ties included.
    std::vector<TemplateMatch> part(std::size_t(pool->size()));
    std::vector<float> part_sum(part.size(), std::numeric_limits<float>::infinity());
    pool->parallel_for(n, [&](std::size_t b, std::size_t e, int chunk) { search(vd, mean, b, e, part[chunk], part_sum[chunk]); });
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
      constexpr double pi = std::numbers::pi;
      if (b_.ccw_panorama_heading()) {
        // The reference: V'(x) = T((x + o) mod X) read as a turn by +2π·o/X, into (−π, π].
        best.rel_rad = 2 * pi * best.offset / X;
        if (best.rel_rad > pi) best.rel_rad -= 2 * pi;
      } else {
        // Columns running clockwise (column u at azimuth heading + π − 2π(u + ½)/W, as rendered
        // panoramas and camera images): turning by +δ moves the content to higher columns, so
        // the view equals the template shifted by o = −δ·X/2π, and the turn is −2π·o/X.
        best.rel_rad = -2 * pi * best.offset / X;
        if (best.rel_rad <= -pi) best.rel_rad += 2 * pi;
      }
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
