// Kernel sources of RatSLAM's opencl blocks (kernels.hpp). Each kernel repeats the order of
// operations of the scalar block it replaces (local_view.cpp, pose_cells.cpp) wherever the result
// feeds a decision, so the device gives the cpu's bits; the comments name the section of
// ratslam.md each one implements and where the order is deliberately different.
#include "algorithms/ratslam/opencl/kernels.hpp"

namespace adequa::ratslam::ocl_kernels {

const char* const kLocalView = R"CLC(
#define NPIX (TX * TY)

FN double clamp01(double v) { double a = (0.0 < v) ? v : 0.0; return (a < 1.0) ? a : 1.0; }
FN int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* §2.1: crop, block means of grey/255, global and patch normalisation, template mean. One work
   group: the sums that the scalar block adds in order (the global mean, the template mean) are
   added in the same order by one work-item, so the view is bit-identical. image: ImageHeader
   (int32 width, int32 height, int64 frame, double time) followed by width·height grey bytes. */
KERNEL void lv_preprocess(GLOBAL const uchar* image, GLOBAL double* v, GLOBAL double* v2, GLOBAL float* view,
                          GLOBAL double* stats, int cx0, int cx1, int cy0, int cy1, double gnorm, int patch,
                          double min_std, int flat_is_one) {
  LOCAL double shared_mean;
  const int width = ((GLOBAL const int*)image)[0];
  const int height = ((GLOBAL const int*)image)[1];
  GLOBAL const uchar* px = image + 24;
  const int x0 = cx0, x1 = cx1 < 0 ? width : cx1, y0 = cy0, y1 = cy1 < 0 ? height : cy1;
  const int bx = (x1 - x0) / TX, by = (y1 - y0) / TY; /* remainders ignored (§2.1.2) */
  const double scale = 1.0 / (255.0 * bx * by);
  for (int e = LID; e < NPIX; e += LSIZE) {
    const int u = e % TX, r = e / TX;
    u32 s = 0; /* integer sums are exact, so any order gives the scalar block's value */
    for (int py = y0 + r * by; py < y0 + (r + 1) * by; ++py)
      for (int q = x0 + u * bx; q < x0 + (u + 1) * bx; ++q) s += px[(i64)py * width + q];
    v[e] = (double)s * scale;
  }
  SYNC();
  if (gnorm > 0) {
    if (LID == 0) {
      double m = 0;
      for (int i = 0; i < NPIX; ++i) m += v[i];
      shared_mean = m / (double)NPIX;
    }
    SYNC();
    const double m = shared_mean;
    if (m > 0)
      for (int e = LID; e < NPIX; e += LSIZE) v[e] = clamp01(v[e] * gnorm / m);
    SYNC();
  }
  GLOBAL double* res = v;
  if (patch > 0) {
    const double n = (double)((2 * patch + 1) * (2 * patch + 1));
    for (int e = LID; e < NPIX; e += LSIZE) {
      const int x = e % TX, y = e / TX;
      double sum = 0;
      for (int dy = -patch; dy <= patch; ++dy)
        for (int dx = -patch; dx <= patch; ++dx) sum += v[clampi(y + dy, 0, TY - 1) * TX + clampi(x + dx, 0, TX - 1)];
      const double m = sum / n;
      double ss = 0;
      for (int dy = -patch; dy <= patch; ++dy)
        for (int dx = -patch; dx <= patch; ++dx) {
          const double d = v[clampi(y + dy, 0, TY - 1) * TX + clampi(x + dx, 0, TX - 1)] - m;
          ss += d * d;
        }
      const double s = sqrt(ss / n);
      double out;
      if (s < min_std) out = 0.5;
      else if (flat_is_one ? s == 0 : s < 1e-9) out = flat_is_one ? 1.0 : 0.5; /* §8.14 */
      else out = clamp01(((v[y * TX + x] - m) / s + 3.0) / 6.0);
      v2[e] = out;
    }
    SYNC();
    res = v2;
  }
  for (int e = LID; e < NPIX; e += LSIZE) view[e] = (float)res[e];
  if (LID == 0) {
    double mu = 0;
    for (int i = 0; i < NPIX; ++i) mu += res[i];
    stats[0] = mu / (double)NPIX;
  }
}

/* Sum of |a[i] − b[i]| in the lane order of the scalar sad(): lane k adds the elements i ≡ k
   (mod 8) in increasing i, then the fixed tree ((l0+l4)+(l1+l5))+((l2+l6)+(l3+l7)). */
FN float sad_row(LOCAL const float* a, LOCAL const float* b, int n) {
  float l[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8)
    for (int k = 0; k < 8; ++k) l[k] += fabs(a[i + k] - b[i + k]);
  if (i + 4 <= n) {
    for (int k = 0; k < 4; ++k) l[k] += fabs(a[i + k] - b[i + k]);
    i += 4;
  }
  for (; i < n; ++i) l[i & 7] += fabs(a[i] - b[i]);
  return ((l[0] + l[4]) + (l[1] + l[5])) + ((l[2] + l[6]) + (l[3] + l[7]));
}

/* §2.2, one work group per template: the view (duplicated along x, so a circular shift is a
   window) and the template in local memory, one work-item per (shift, row) SAD, D(o) added over
   rows in row order (as the scalar search), and the best shift by a tree reduction in local
   memory. The order (sum, offset) is a total order, so the tree finds the scalar search's answer
   (its branch-and-bound is exact: the lowest sum, ties to the smaller offset). A template that
   the mean prefilter rejects gets offset −1. */
KERNEL void lv_compare(GLOBAL const float* view, GLOBAL const float* store, GLOBAL const float* means,
                       GLOBAL const double* stats, GLOBAL float* best_sum, GLOBAL int* best_off, double prefilter) {
  LOCAL float vdup[TY * 2 * TX];
  LOCAL float tmpl[NPIX];
  LOCAL float rows[NSHIFT * TY];
  LOCAL float red_s[WG_CMP];
  LOCAL int red_o[WG_CMP];
  const int n = GROUP;
  if (fabs(stats[0] - (double)means[n]) > prefilter) { /* uniform over the group */
    if (LID == 0) {
      best_sum[n] = POS_INF;
      best_off[n] = -1;
    }
    return;
  }
  for (int e = LID; e < TY * 2 * TX; e += LSIZE) {
    const int y = e / (2 * TX), x = e - y * 2 * TX;
    vdup[e] = view[y * TX + (x % TX)];
  }
  GLOBAL const float* t = store + (i64)n * NPIX;
  for (int e = LID; e < NPIX; e += LSIZE) tmpl[e] = t[e];
  SYNC();
  for (int p = LID; p < NSHIFT * TY; p += LSIZE) {
    const int s = p / TY, y = p - s * TY, o = s * STEP;
#if PANO
    /* D(o) = Σ_y Σ_x |V'(x, y) − T((x + o) mod X, y)|: the view window starting at X − o */
    rows[p] = sad_row(vdup + y * 2 * TX + (TX - o), tmpl + y * TX, TX);
#else
    /* D(o) = Σ_y Σ_{x<X−2S} |V'(S + x, y) − T(o + x, y)| */
    rows[p] = sad_row(vdup + y * 2 * TX + SHIFT, tmpl + y * TX + o, CW);
#endif
  }
  SYNC();
  float bs = POS_INF;
  int bo = -1;
  for (int s = LID; s < NSHIFT; s += LSIZE) {
    float d = 0;
    for (int y = 0; y < TY; ++y) d += rows[s * TY + y];
    if (d < bs) {
      bs = d;
      bo = s * STEP;
    }
  }
  red_s[LID] = bs;
  red_o[LID] = bo;
  SYNC();
  for (int h = LSIZE / 2; h > 0; h >>= 1) {
    if (LID < h) {
      const float os = red_s[LID + h];
      const int oo = red_o[LID + h];
      if (oo >= 0 && (red_o[LID] < 0 || os < red_s[LID] || (os == red_s[LID] && oo < red_o[LID]))) {
        red_s[LID] = os;
        red_o[LID] = oo;
      }
    }
    SYNC();
  }
  if (LID == 0) {
    best_sum[n] = red_s[0];
    best_off[n] = red_o[0];
  }
}

/* §2.2–2.3: the best template (lowest sum, ties to the lower id) by a tree reduction in local
   memory, the error and heading, the decision, the ViewMatchMsg (u32 vt, learnt, templates, pad;
   double rel_rad, error) and, for a new template, its append to the store, all on the device. */
KERNEL void lv_select(GLOBAL const float* best_sum, GLOBAL const int* best_off, int count, GLOBAL const float* view,
                      GLOBAL const double* stats, GLOBAL float* store, GLOBAL float* means, GLOBAL uchar* match,
                      double threshold, double area) {
  LOCAL float red_s[WG_ONE];
  LOCAL int red_n[WG_ONE];
  LOCAL int red_o[WG_ONE];
  LOCAL int learn;
  float bs = POS_INF;
  int bn = -1, bo = 0;
  for (int n = LID; n < count; n += LSIZE)
    if (best_off[n] >= 0 && best_sum[n] < bs) {
      bs = best_sum[n];
      bn = n;
      bo = best_off[n];
    }
  red_s[LID] = bs;
  red_n[LID] = bn;
  red_o[LID] = bo;
  SYNC();
  for (int h = LSIZE / 2; h > 0; h >>= 1) {
    if (LID < h) {
      const float os = red_s[LID + h];
      const int on = red_n[LID + h];
      if (on >= 0 && (red_n[LID] < 0 || os < red_s[LID] || (os == red_s[LID] && on < red_n[LID]))) {
        red_s[LID] = os;
        red_n[LID] = on;
        red_o[LID] = red_o[LID + h];
      }
    }
    SYNC();
  }
  if (LID == 0) {
    const int id = red_n[0];
    double error = (double)POS_INF, rel = 0;
    if (id >= 0) {
      error = (double)red_s[0] / area;
#if PANO
#if CCW
      // The reference's reading (compat): columns counter-clockwise, a turn by +2π·o/X.
      rel = 2 * M_PI * red_o[0] / TX;
      if (rel > M_PI) rel -= 2 * M_PI;
#else
      // Default: columns run clockwise as in rendered panoramas (LocalView::compare).
      rel = -2 * M_PI * red_o[0] / TX;
      if (rel <= -M_PI) rel += 2 * M_PI;
#endif
#endif
    }
    const int matched = id >= 0 && error <= threshold;
    GLOBAL u32* mu = (GLOBAL u32*)match;
    mu[0] = matched ? (u32)id : (u32)count;
    mu[1] = matched ? 0u : 1u;
    mu[2] = (u32)count + (matched ? 0u : 1u);
    mu[3] = 0u;
    GLOBAL double* md = (GLOBAL double*)(match + 16);
    md[0] = matched ? rel : 0.0;
    md[1] = isfinite(error) ? error : -1.0;
    learn = !matched;
  }
  SYNC();
  if (learn) {
    for (int e = LID; e < NPIX; e += LSIZE) store[(i64)count * NPIX + e] = view[e];
    if (LID == 0) means[count] = (float)stats[0];
  }
}
)CLC";

const char* const kViewCells = R"CLC(
FN int wrapi(int i, int n) { return ((i % n) + n) % n; }

/* §3.3 for one view-template event, on one work-item (it is a handful of scalar steps). The
   records (x, y, θ, decay) and the state (u32 count, current_vt, prev_vt, pad; double
   vt_delta_pc_th) stay on the device. match: ViewMatchMsg; centre: CentreMsg (x, y, θ) or, on the
   first frame, the initial centre; inject: InjectMsg (u32 vt, prev_vt, vt_count; i32 inject, x, y,
   th, pad; double energy, vt_delta_pc_th). */
KERNEL void vc_event(GLOBAL const uchar* match, GLOBAL const double* centre, int has_centre, double init_x,
                     double init_y, double init_th, GLOBAL double* rx, GLOBAL double* ry, GLOBAL double* rth,
                     GLOBAL double* rdecay, GLOBAL uchar* state, GLOBAL uchar* inject, double A, double e_max, int N,
                     int NT, int newest_wrap, int stale, int truncate_inj) {
  if (GID != 0) return;
  GLOBAL u32* st = (GLOBAL u32*)state;
  GLOBAL double* st_delta = (GLOBAL double*)(state + 16);
  const u32 vt = ((GLOBAL const u32*)match)[0];
  const double rel = ((GLOBAL const double*)(match + 16))[0];
  const double cx = has_centre ? centre[0] : init_x, cy = has_centre ? centre[1] : init_y,
               cth = has_centre ? centre[2] : init_th;
  const u32 nvt = st[0];
  int inj = 0, ix = 0, iy = 0, ith = 0;
  double energy = 0;
  if (vt >= nvt) { /* a new template: a record at the current centre, no injection */
    rx[nvt] = cx;
    ry[nvt] = cy;
    rth[nvt] = cth;
    rdecay[nvt] = A;
    st[0] = nvt + 1;
  } else {
    /* the 10 newest templates never inject; the reference's unsigned N_vt − 10 (§8.4) */
    const int old_enough = newest_wrap ? (vt < nvt - 10u) : ((i64)vt < (i64)nvt - 10);
    if (old_enough) {
      if (vt == st[1]) rdecay[vt] += A;
      const double E = e_max * (30.0 - exp(1.2 * rdecay[vt])) / 30.0;
      if (E > 0) {
        const double dth = rel * NT / (2 * M_PI);
        if (stale) st_delta[0] = dth;
        double th = rth[vt] + dth;
        if (th < 0) th += NT;
        if (th >= NT) th -= NT;
        inj = 1;
        energy = E;
        if (truncate_inj) { /* §8.5 */
          ix = (int)rx[vt];
          iy = (int)ry[vt];
          ith = (int)th;
        } else {
          ix = wrapi((int)round(rx[vt]), N);
          iy = wrapi((int)round(ry[vt]), N);
          ith = wrapi((int)round(th), NT);
        }
      }
    }
  }
  if (!stale) st_delta[0] = rel * NT / (2 * M_PI);
  st[2] = st[1];
  st[1] = vt;
  GLOBAL u32* iu = (GLOBAL u32*)inject;
  iu[0] = vt;
  iu[1] = st[2];
  iu[2] = st[0];
  GLOBAL int* ii = (GLOBAL int*)inject;
  ii[3] = inj;
  ii[4] = ix;
  ii[5] = iy;
  ii[6] = ith;
  ii[7] = 0;
  GLOBAL double* id = (GLOBAL double*)(inject + 32);
  id[0] = energy;
  id[1] = st_delta[0];
}

/* §3.3 step 3, data-parallel over the records: decay ← max(A, decay − restore). */
KERNEL void vc_decay(GLOBAL double* rdecay, GLOBAL const uchar* state, double A, double restore) {
  const int i = GID;
  if ((u32)i >= ((GLOBAL const u32*)state)[0]) return;
  const double d = rdecay[i] - restore;
  rdecay[i] = (A < d) ? d : A;
}
)CLC";

const char* const kPoseCells = R"CLC(
#define L (N * N)
#define CELLS (L * NT)
FN int wrapi(int i, int n) { return ((i % n) + n) % n; }

/* §3.3: adds the injection's energy to one cell (InjectMsg: i32 inject at +12, x, y, th; double
   energy at +32); out-of-range cells are dropped. */
KERNEL void pc_inject(GLOBAL float* P, GLOBAL const uchar* inj) {
  if (GID != 0) return;
  GLOBAL const int* m = (GLOBAL const int*)inj;
  if (!m[3]) return;
  const int x = m[4], y = m[5], th = m[6];
  if (x < 0 || x >= N || y < 0 || y >= N || th < 0 || th >= NT) return;
  P[(th * N + y) * N + x] += (float)((GLOBAL const double*)(inj + 32))[0];
}

/* §3.4 steps 1–2: the separable circular 3-D convolution as three 1-D passes, one work-item per
   cell. The taps are added in the scalar block's order; the scalar block skips zero rows and
   layers, whose terms add +0 here, which changes no bit. */
KERNEL void pc_conv_x(GLOBAL const float* in, GLOBAL float* out, GLOBAL const float* w, int r) {
  const int c = GID;
  if (c >= CELLS) return;
  const int i = c % N, row = c - i;
  float s = 0;
  for (int d = 0; d <= 2 * r; ++d) s += w[d] * in[row + wrapi(i + d - r, N)];
  out[c] = s;
}
KERNEL void pc_conv_y(GLOBAL const float* in, GLOBAL float* out, GLOBAL const float* w, int r) {
  const int c = GID;
  if (c >= CELLS) return;
  const int i = c % N, j = (c / N) % N, base = c - j * N - i;
  float s = 0;
  for (int d = -r; d <= r; ++d) s += w[d + r] * in[base + wrapi(j + d, N) * N + i];
  out[c] = s;
}
KERNEL void pc_conv_th(GLOBAL const float* in, GLOBAL float* out, GLOBAL const float* w, int r) {
  const int c = GID;
  if (c >= CELLS) return;
  const int k = c / L, rest = c - k * L;
  float s = 0;
  for (int d = -r; d <= r; ++d) s += w[d + r] * in[wrapi(k + d, NT) * L + rest];
  out[c] = s;
}
/* Steps 2–3: P = Q − (C along θ), then global inhibition max(P − g, 0). */
KERNEL void pc_inhibit(GLOBAL float* P, GLOBAL const float* Q, GLOBAL const float* C, GLOBAL const float* w, int r,
                       float g) {
  const int c = GID;
  if (c >= CELLS) return;
  const int k = c / L, rest = c - k * L;
  float out = Q[c];
  for (int d = -r; d <= r; ++d) out -= w[d + r] * C[wrapi(k + d, NT) * L + rest];
  const float v = out - g;
  P[c] = v > 0.0f ? v : 0.0f;
}
/* Step 4: per-layer sums by a tree reduction in local memory (one group per layer), then the total
   over layers in order and the scale. The tree adds in another order than the scalar block, so the
   double total may differ in its last bits; the float 1/total it gives is the same unless the two
   totals straddle a float rounding boundary (about 1 frame in 10^7). */
KERNEL void pc_layer_sum(GLOBAL const float* P, GLOBAL double* sums) {
  LOCAL double red[WG_ONE];
  const int k = GROUP;
  double s = 0;
  for (int c = LID; c < L; c += LSIZE) s += (double)P[k * L + c];
  red[LID] = s;
  SYNC();
  for (int h = LSIZE / 2; h > 0; h >>= 1) {
    if (LID < h) red[LID] += red[LID + h];
    SYNC();
  }
  if (LID == 0) sums[k] = red[0];
}
KERNEL void pc_total(GLOBAL const double* sums, GLOBAL double* stats, GLOBAL float* inv) {
  if (GID != 0) return;
  double t = 0;
  for (int k = 0; k < NT; ++k) t += sums[k];
  stats[0] = t;
  inv[0] = t > 0 ? (float)(1.0 / t) : 0.0f;
}
KERNEL void pc_scale(GLOBAL float* P, GLOBAL const float* inv) {
  const int c = GID;
  if (c < CELLS) P[c] *= inv[0];
}
/* Step 5: bilinear shift of each layer (one group per layer) by its own (si, sj) and weights
   (w00, w10, w01, w11), `steps` times; tmp is a same-size scratch; ts holds (si, sj, corner). */
KERNEL void pc_translate(GLOBAL float* P, GLOBAL float* tmp, GLOBAL const float* tw, GLOBAL const int* ts, int steps) {
  const int k = GROUP;
  GLOBAL float* layer = P + k * L;
  GLOBAL float* t = tmp + k * L;
  const float w00 = tw[4 * k], w10 = tw[4 * k + 1], w01 = tw[4 * k + 2], w11 = tw[4 * k + 3];
  const int si = ts[3 * k], sj = ts[3 * k + 1], corner = ts[3 * k + 2];
  for (int s = 0; s < steps; ++s) {
    for (int c = LID; c < L; c += LSIZE) t[c] = layer[c];
    SYNC();
    for (int c = LID; c < L; c += LSIZE) {
      const int i = c % N, j = c / N, ii = wrapi(i - si, N);
      GLOBAL const float* r0 = t + j * N;
      GLOBAL const float* r1 = t + wrapi(j - sj, N) * N;
      /* compat (§8.7): the corner cell loses its two one-axis wrap terms, as in the reference */
      const float a10 = c == corner ? 0.0f : w10, a01 = c == corner ? 0.0f : w01;
      layer[c] = w00 * r0[i] + a10 * r0[ii] + a01 * r1[i] + w11 * r1[ii];
    }
    SYNC();
  }
}
/* Step 6: P'[k] = (1 − w)·P[k − s1] + w·P[k − s2]. */
KERNEL void pc_rotate(GLOBAL const float* P, GLOBAL float* out, int s1, int s2, float fw, float fw1) {
  const int c = GID;
  if (c >= CELLS) return;
  const int k = c / L, rest = c - k * L;
  out[c] = fw1 * P[wrapi(k - s1, NT) * L + rest] + fw * P[wrapi(k - s2, NT) * L + rest];
}
/* Step 7: the arg-max cell (the first maximum in θ-major order: a total order, so the tree in
   local memory finds the scalar scan's cell), then the marginal sums of the 7×7×7 box around it,
   added in the scalar block's order by one work-item. stats: [0] the total of step 4, [1..7] x
   sums, [8..14] y sums, [15..21] θ sums, [22..24] the arg-max (i, j, k). */
KERNEL void pc_find_centre(GLOBAL const float* P, GLOBAL double* stats) {
  LOCAL float rv[WG_ONE];
  LOCAL int ri[WG_ONE];
  float m = 0;
  int mi = -1;
  for (int c = LID; c < CELLS; c += LSIZE)
    if (mi < 0 || P[c] > m) {
      m = P[c];
      mi = c;
    }
  rv[LID] = m;
  ri[LID] = mi;
  SYNC();
  for (int h = LSIZE / 2; h > 0; h >>= 1) {
    if (LID < h) {
      const float ov = rv[LID + h];
      const int oi = ri[LID + h];
      if (oi >= 0 && (ri[LID] < 0 || ov > rv[LID] || (ov == rv[LID] && oi < ri[LID]))) {
        rv[LID] = ov;
        ri[LID] = oi;
      }
    }
    SYNC();
  }
  if (LID == 0) {
    const int best = ri[0];
    const int bi = best % N, bj = (best / N) % N, bk = best / L;
    double sx[7] = {0, 0, 0, 0, 0, 0, 0}, sy[7] = {0, 0, 0, 0, 0, 0, 0}, st[7] = {0, 0, 0, 0, 0, 0, 0};
    for (int dk = -3; dk <= 3; ++dk)
      for (int dj = -3; dj <= 3; ++dj)
        for (int di = -3; di <= 3; ++di) {
          const double v = (double)P[(wrapi(bk + dk, NT) * N + wrapi(bj + dj, N)) * N + wrapi(bi + di, N)];
          sx[di + 3] += v;
          sy[dj + 3] += v;
          st[dk + 3] += v;
        }
    for (int d = 0; d < 7; ++d) {
      stats[1 + d] = sx[d];
      stats[8 + d] = sy[d];
      stats[15 + d] = st[d];
    }
    stats[22] = bi;
    stats[23] = bj;
    stats[24] = bk;
  }
}
)CLC";

const char* const kWrapPi = R"CLC(
/* wrap_π into (−π, π], as experience_map.cpp. */
FN double wrap_pi(double a) {
  if (a > 3 * M_PI || a < -3 * M_PI) a = fmod(a, 2 * M_PI);
  if (a > M_PI) a -= 2 * M_PI;
  else if (a <= -M_PI) a += 2 * M_PI;
  if (a > M_PI) a -= 2 * M_PI;
  else if (a <= -M_PI) a += 2 * M_PI;
  return a;
}
)CLC";

const char* const kRelax = R"CLC(

/* The Jacobi variant of §4.3 (flagged: it is not the reference's Gauss–Seidel sweep). Pass 1, per
   link: its residual from the poses of the previous iteration. nodes: Experience (double x, y,
   th; u32 vt; pad; i64 frame: 5 words); links: Link (u32 from, to; double d, h, f, t: 5 words);
   res: 3 doubles per link. */
FN void link_residual(GLOBAL const double* nodes, GLOBAL const double* links, GLOBAL double* res, int l) {
  GLOBAL const double* lk = links + 5 * l;
  GLOBAL const u32* ends = (GLOBAL const u32*)lk;
  GLOBAL const double* a = nodes + 5 * (i64)ends[0];
  GLOBAL const double* b = nodes + 5 * (i64)ends[1];
  const double px = a[0] + lk[1] * cos(a[2] + lk[2]);
  const double py = a[1] + lk[1] * sin(a[2] + lk[2]);
  res[3 * l] = b[0] - px;
  res[3 * l + 1] = b[1] - py;
  res[3 * l + 2] = wrap_pi(b[2] - (a[2] + lk[3]));
}
/* Pass 2, per node: the mean of its links' corrections (+ at the 'from' end, − at the 'to' end,
   as the sequential update), times c, in the fixed order of the adjacency lists (adj entry =
   2·link + (1 if the node is the link's 'to' end)). Averaging over the degree keeps a node with
   several links from taking several full steps at once. */
FN void node_update(GLOBAL double* nodes, GLOBAL const int* adj_off, GLOBAL const int* adj, GLOBAL const double* res, double c, int i) {
  const int b = adj_off[i], e = adj_off[i + 1];
  if (b == e) return;
  double sx = 0, sy = 0, sth = 0;
  for (int q = b; q < e; ++q) {
    const int l = adj[q] >> 1;
    const double sign = (adj[q] & 1) ? -1.0 : 1.0;
    sx += sign * res[3 * l];
    sy += sign * res[3 * l + 1];
    sth += sign * res[3 * l + 2];
  }
  const double k = c / (double)(e - b);
  GLOBAL double* n = nodes + 5 * (i64)i;
  n[0] += k * sx;
  n[1] += k * sy;
  n[2] = wrap_pi(n[2] + k * sth);
}
/* One work-item per link. */
KERNEL void em_link_residuals(GLOBAL const double* nodes, GLOBAL const double* links, int nlinks, GLOBAL double* res) {
  const int l = GID;
  if (l < nlinks) link_residual(nodes, links, res, l);
}
/* One work-item per node. */
KERNEL void em_node_update(GLOBAL double* nodes, int nnodes, GLOBAL const int* adj_off, GLOBAL const int* adj,
                           GLOBAL const double* res, double c) {
  const int i = GID;
  if (i < nnodes) node_update(nodes, adj_off, adj, res, c, i);
}
/* The same two passes for `loops` iterations in one launch, as one work group (barriers between
   the passes): for maps up to a few thousand nodes the relaxation is launch-bound, and this
   replaces 2·loops launches by one. Same arithmetic, same order per node, same bits. */
KERNEL void em_relax_group(GLOBAL double* nodes, int nnodes, GLOBAL const double* links, int nlinks,
                           GLOBAL const int* adj_off, GLOBAL const int* adj, GLOBAL double* res, double c, int loops) {
  for (int it = 0; it < loops; ++it) {
    for (int l = LID; l < nlinks; l += LSIZE) link_residual(nodes, links, res, l);
    SYNC();
    for (int i = LID; i < nnodes; i += LSIZE) node_update(nodes, adj_off, adj, res, c, i);
    SYNC();
  }
}
)CLC";

const char* const kMapUpdate = R"CLC(

/* §4.1, one work-item. s: the accumulator state (Δx, Δy, φ, τ) and the dead-reckoned pose
   (x, y, θ, time), 8 doubles kept on the device between frames. First the reset of the previous
   frame's SET (MapStateMsg, when has_state), then, when the odometry is valid, the heading before
   the translation, in OdometryAccumulator::integrate's order of operations (FP_CONTRACT off). The
   only difference from the host: this cos/sin are the device's (OpenCL allows 4 ulp). */
KERNEL void em_integrate(GLOBAL const uchar* odom, GLOBAL const uchar* state, int has_state, GLOBAL double* s,
                         GLOBAL double* acc, GLOBAL double* pose) {
  if (GID != 0) return;
  if (has_state && *(GLOBAL const u32*)(state + ST_RESET)) {
    s[0] = 0;
    s[1] = 0;
    s[2] = *(GLOBAL const double*)(state + ST_PHI);
    if (*(GLOBAL const u32*)(state + ST_RESET_TIME)) s[3] = 0;
  }
  if (*(GLOBAL const int*)(odom + ODO_VALID)) {
    const double v = *(GLOBAL const double*)(odom + ODO_V);
    const double w = *(GLOBAL const double*)(odom + ODO_W);
    const double dt = *(GLOBAL const double*)(odom + ODO_DT);
    s[2] = wrap_pi(s[2] + w * dt);
    s[0] += v * dt * cos(s[2]);
    s[1] += v * dt * sin(s[2]);
    s[3] += dt;
    s[6] = wrap_pi(s[6] + w * dt);
    s[4] += v * dt * cos(s[6]);
    s[5] += v * dt * sin(s[6]);
    s[7] += dt;
  }
  for (int k = 0; k < 4; ++k) {
    acc[k] = s[k];
    pose[k] = s[4 + k];
  }
}

/* add_goal (§4.5): the nearest node to node `target` within RADIUS, as GoalPlanner::add_goal
   (strictly nearer replaces; among equal distances the lower id). One work group: a strided scan
   per work-item (ascending ids, so its own ties keep the lower id), then a tree reduction on
   (distance, id). nodes: Experience (x, y, θ, vt, frame: 5 words). out[0]: the id or −1. */
KERNEL void em_nearest(GLOBAL const double* nodes, int n, int target, GLOBAL int* out) {
  LOCAL double bd[WG_ONE];
  LOCAL int bi[WG_ONE];
  const double x = nodes[5 * (i64)target], y = nodes[5 * (i64)target + 1];
  double d0 = RADIUS;
  int i0 = -1;
  for (int i = LID; i < n; i += LSIZE) {
    const double d = hypot(nodes[5 * (i64)i] - x, nodes[5 * (i64)i + 1] - y);
    if (d < d0) {
      d0 = d;
      i0 = i;
    }
  }
  bd[LID] = d0;
  bi[LID] = i0;
  SYNC();
  for (int h = WG_ONE / 2; h > 0; h /= 2) {
    if (LID < h) {
      const double d = bd[LID + h];
      const int i = bi[LID + h];
      if (i >= 0 && (d < bd[LID] || (d == bd[LID] && (bi[LID] < 0 || i < bi[LID])))) {
        bd[LID] = d;
        bi[LID] = i;
      }
    }
    SYNC();
  }
  if (LID == 0) out[0] = bi[0];
}

/* Shortest paths (§4.5: the links as an undirected graph, cost t) by Bellman–Ford with
   double-buffered (Jacobi) relaxation: each iteration every node takes the best of its own value
   and dist[j] + w over its arcs, reading only the previous iteration's buffers and writing only its
   own entries of the next ones, so no atomics are needed. Graph in CSR: off[n + 1], arc_to and
   arc_w per arc (both directions of every link, self-loops left out).
   Tie rule (deterministic, independent of the arc order and of the work partition): a candidate
   (c, j) replaces (dist, pred) when c < dist, or c == dist and j < pred — so at the fixed point
   pred[i] is the lowest id j with dist[j] + w(j, i) == dist[i]. When every node's shortest path is
   unique this is Dijkstra's tree, and since dist is then summed along the same path in the same
   order, the same bits. Returns whether the node's entry changed. */
FN int sssp_relax(int i, GLOBAL const int* off, GLOBAL const int* to, GLOBAL const double* w, GLOBAL const double* d,
                  GLOBAL const int* p, GLOBAL double* dn, GLOBAL int* pn) {
  double bd = d[i];
  int bp = p[i];
  const int e = off[i + 1];
  for (int q = off[i]; q < e; ++q) {
    const int j = to[q];
    const double dj = d[j];
    if (dj == POS_INF) continue;
    const double c = dj + w[q];
    if (c < bd || (c == bd && j < bp)) {
      bd = c;
      bp = j;
    }
  }
  dn[i] = bd;
  pn[i] = bp;
  return bd != d[i] || bp != p[i];
}

KERNEL void em_sssp_init(GLOBAL double* d, GLOBAL int* p, int n, int src) {
  const int i = GID;
  if (i >= n) return;
  d[i] = i == src ? 0.0 : (double)POS_INF;
  p[i] = -1;
}

/* One iteration over the whole device (one work-item per node, groups of WG_STEP): reads (d, p),
   writes (dn, pn); each group writes whether any of its nodes changed to flags[flag_base + GROUP] (a
   reduction in local memory, so no two work-items write the same word). */
KERNEL void em_sssp_step(GLOBAL const int* off, GLOBAL const int* to, GLOBAL const double* w, int n,
                         GLOBAL const double* d, GLOBAL const int* p, GLOBAL double* dn, GLOBAL int* pn,
                         GLOBAL int* flags, int flag_base) {
  LOCAL int ch[WG_STEP];
  const int i = GID;
  ch[LID] = i < n ? sssp_relax(i, off, to, w, d, p, dn, pn) : 0;
  SYNC();
  for (int h = WG_STEP / 2; h > 0; h /= 2) {
    if (LID < h) ch[LID] |= ch[LID + h];
    SYNC();
  }
  if (LID == 0) flags[flag_base + GROUP] = ch[0];
}

/* The whole search in one launch, as one work group (barriers between iterations): initialise,
   iterate until an iteration changes nothing (or max_iter), ping-ponging between (d0, p0) and
   (d1, p1). The last iteration changed nothing, so both buffers hold the result. info[0]: the
   iterations run; info[1]: 1 when converged. */
KERNEL void em_sssp_group(GLOBAL const int* off, GLOBAL const int* to, GLOBAL const double* w, int n, int src,
                          GLOBAL double* d0, GLOBAL int* p0, GLOBAL double* d1, GLOBAL int* p1, int max_iter,
                          GLOBAL int* info) {
  LOCAL int ch[WG_ONE];
  for (int i = LID; i < n; i += LSIZE) {
    d0[i] = i == src ? 0.0 : (double)POS_INF;
    p0[i] = -1;
  }
  SYNC();
  int it = 0, converged = 0;
  while (it < max_iter) {
    GLOBAL double* dc = (it & 1) ? d1 : d0;
    GLOBAL int* pc = (it & 1) ? p1 : p0;
    GLOBAL double* dn = (it & 1) ? d0 : d1;
    GLOBAL int* pn = (it & 1) ? p0 : p1;
    int mine = 0;
    for (int i = LID; i < n; i += LSIZE) mine |= sssp_relax(i, off, to, w, dc, pc, dn, pn);
    ch[LID] = mine;
    SYNC();
    for (int h = WG_ONE / 2; h > 0; h /= 2) {
      if (LID < h) ch[LID] |= ch[LID + h];
      SYNC();
    }
    const int any = ch[0];
    ++it;
    SYNC(); /* every work-item has read ch[0] before the next iteration overwrites it */
    if (!any) {
      converged = 1;
      break;
    }
  }
  if (LID == 0) {
    info[0] = it;
    info[1] = converged;
  }
}

/* The waypoint of §4.5, one work-item (a walk along one path): from the goal towards the current
   node (excluded) over the predecessors of the last plan (pred_n entries), stopping at the first
   node within WAYPOINT_RADIUS of the current node; else the node next to the current one on the
   path, else the goal. Writes the waypoint id, the subgoal distance and the bearing relative to
   the current node's heading into the NavMsg (offsets NAV_WAYPOINT, NAV_DIST, NAV_BEARING), as
   GoalPlanner::update. */
KERNEL void em_waypoint(GLOBAL const double* nodes, int n, GLOBAL const int* pred, int pred_n, int goal, int current,
                        GLOBAL uchar* nav) {
  if (GID != 0) return;
  const double cx = nodes[5 * (i64)current], cy = nodes[5 * (i64)current + 1], cth = nodes[5 * (i64)current + 2];
  int node = goal, before_current = -1, waypoint = -1;
  for (int guard = 0; node >= 0 && guard <= n; ++guard) {
    if (node == current) break;
    GLOBAL const double* e = nodes + 5 * (i64)node;
    if (hypot(e[0] - cx, e[1] - cy) < WAYPOINT_RADIUS) {
      waypoint = node;
      break;
    }
    const int p = node < pred_n ? pred[node] : -1;
    if (p == current) before_current = node;
    node = p;
  }
  if (waypoint < 0) waypoint = before_current >= 0 ? before_current : goal;
  GLOBAL const double* wp = nodes + 5 * (i64)waypoint;
  *(GLOBAL i64*)(nav + NAV_WAYPOINT) = waypoint;
  *(GLOBAL double*)(nav + NAV_DIST) = hypot(wp[0] - cx, wp[1] - cy);
  *(GLOBAL double*)(nav + NAV_BEARING) = wrap_pi(atan2(wp[1] - cy, wp[0] - cx) - cth);
}
)CLC";

}  // namespace adequa::ratslam::ocl_kernels
