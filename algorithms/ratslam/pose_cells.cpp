#include "algorithms/ratslam/pose_cells.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

namespace adequa::ratslam {

namespace {
constexpr double kPi = std::numbers::pi;
inline int wrap(int i, int n) { return ((i % n) + n) % n; }
// Per-thread scratch for the layer functions (they run on pool threads).
float* scratch(std::size_t n) {
  thread_local std::vector<float> buf;
  if (buf.size() < n) buf.resize(n);
  return buf.data();
}
// Element-wise kernels in GCC/Clang vector extensions (8 lanes: two SSE operations in the default
// clone, one AVX operation in the avx2 clone). Each output element sees exactly the scalar
// operations in the scalar order (no sum crosses elements, no fused multiply-add: ISO C++ mode
// has -ffp-contract=off), so the results are bit for bit those of the plain loops.
typedef float v8f __attribute__((vector_size(32)));
typedef int v8i __attribute__((vector_size(32)));
// (Loads and stores through references: a vector passed or returned by value would make the
// default and avx2 clones disagree on the calling convention.)
inline void ld(v8f& v, const float* p) { std::memcpy(&v, p, sizeof v); }
inline void st(float* p, const v8f& v) { std::memcpy(p, &v, sizeof v); }

__attribute__((target_clones("avx2", "default")))
bool any_nonzero(const float* p, std::size_t n) {
  std::size_t i = 0;
  v8i any = {0, 0, 0, 0, 0, 0, 0, 0};
  for (; i + 8 <= n; i += 8) {
    v8f v;
    ld(v, p + i);
    any |= (v != 0.0f);
  }
  for (int k = 0; k < 8; ++k)
    if (any[k]) return true;
  for (; i < n; ++i)
    if (p[i] != 0.0f) return true;
  return false;
}
// y[i] += a·x[i]
__attribute__((target_clones("avx2", "default")))
void axpy(float* y, const float* x, float a, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f u, v;
    ld(u, y + i);
    ld(v, x + i);
    u += a * v;
    st(y + i, u);
  }
  for (; i < n; ++i) y[i] += a * x[i];
}
// y[i] −= a·x[i]
__attribute__((target_clones("avx2", "default")))
void axmy(float* y, const float* x, float a, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f u, v;
    ld(u, y + i);
    ld(v, x + i);
    u -= a * v;
    st(y + i, u);
  }
  for (; i < n; ++i) y[i] -= a * x[i];
}
// out[i] = a·p[i] + b·q[i]
__attribute__((target_clones("avx2", "default")))
void blend(float* out, const float* p, const float* q, float a, float b, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f u, v;
    ld(u, p + i);
    ld(v, q + i);
    const v8f o = a * u + b * v;
    st(out + i, o);
  }
  for (; i < n; ++i) out[i] = a * p[i] + b * q[i];
}
// y[i] *= a
__attribute__((target_clones("avx2", "default")))
void scale(float* y, float a, std::size_t n) {
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f u;
    ld(u, y + i);
    u *= a;
    st(y + i, u);
  }
  for (; i < n; ++i) y[i] *= a;
}
// §3.4.3 on one layer: y[i] = max(y[i] − g, 0); returns Σ y in double, added in index order.
// Zero rows are skipped in the sum (adding +0 changes nothing), the rest added one by one.
__attribute__((target_clones("avx2", "default")))
double inhibit_and_sum(float* y, float g, int rows, int cols) {
  const std::size_t n = std::size_t(rows) * cols;
  std::size_t i = 0;
  const v8f zero = {0, 0, 0, 0, 0, 0, 0, 0};
  for (; i + 8 <= n; i += 8) {
    v8f v;
    ld(v, y + i);
    v -= g;
    const v8f o = v > 0.0f ? v : zero;
    st(y + i, o);
  }
  for (; i < n; ++i) {
    const float v = y[i] - g;
    y[i] = v > 0.0f ? v : 0.0f;
  }
  double s = 0;
  for (int r = 0; r < rows; ++r) {
    const float* row = y + std::size_t(r) * cols;
    if (!any_nonzero(row, std::size_t(cols))) continue;
    for (int c = 0; c < cols; ++c) s += row[c];
  }
  return s;
}
// One row of a circular 1-D convolution: dst[i] = Σ_d w[d]·pad[i + d], d in order, for i < n;
// pad holds the circularly padded row and at least 8 readable floats of slack past n + taps − 1.
__attribute__((target_clones("avx2", "default")))
void conv_row(const float* pad, const float* w, int taps, float* dst, int n) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f s = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int d = 0; d < taps; ++d) {
      v8f v;
      ld(v, pad + i + d);
      s += w[d] * v;
    }
    st(dst + i, s);
  }
  if (i < n) {
    v8f s = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int d = 0; d < taps; ++d) {
      v8f v;
      ld(v, pad + i + d);
      s += w[d] * v;
    }
    float tmp[8];
    st(tmp, s);
    for (int k = 0; i + k < n; ++k) dst[i + k] = tmp[k];
  }
}
// §3.4.5 bilinear step of one row: out[i] = w00·r0[i] + w10·r0s[i] + w01·r1[i] + w11·r1s[i]
// (r0s, r1s: the rows shifted by one cell along i), added left to right like the scalar formula.
__attribute__((target_clones("avx2", "default")))
void bilinear_row(float* out, const float* r0, const float* r0s, const float* r1, const float* r1s, float w00, float w10,
                  float w01, float w11, int n) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    v8f a, b, c, d;
    ld(a, r0 + i);
    ld(b, r0s + i);
    ld(c, r1 + i);
    ld(d, r1s + i);
    const v8f o = w00 * a + w10 * b + w01 * c + w11 * d;
    st(out + i, o);
  }
  for (; i < n; ++i) out[i] = w00 * r0[i] + w10 * r0s[i] + w01 * r1[i] + w11 * r1s[i];
}
// Largest element and the first index holding it (the strict > scan's answer).
__attribute__((target_clones("avx2", "default")))
std::size_t first_max(const float* p, std::size_t n, float& m) {
  std::size_t i = 0;
  float best = p[0];
  if (n >= 8) {
    v8f mx;
    ld(mx, p);
    for (i = 8; i + 8 <= n; i += 8) {
      v8f v;
      ld(v, p + i);
      mx = v > mx ? v : mx;
    }
    for (int k = 0; k < 8; ++k) best = mx[k] > best ? mx[k] : best;
  }
  for (; i < n; ++i) best = p[i] > best ? p[i] : best;
  m = best;
  for (std::size_t c = 0; c < n; ++c)
    if (p[c] == best) return c;
  return 0;  // NaN: the strict > scan never moves off the first cell
}
std::vector<float> gaussian_1d(int dim, int sigma) {
  std::vector<double> w(static_cast<std::size_t>(dim));
  const int r = dim / 2;
  double sum = 0;
  for (int d = -r; d <= r; ++d) sum += (w[std::size_t(d + r)] = std::exp(-double(d * d) / (2.0 * sigma * sigma)));
  std::vector<float> out(w.size());
  for (std::size_t i = 0; i < w.size(); ++i) out[i] = float(w[i] / sum);
  return out;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// ViewCells (FB2, §3.3)

ViewCells::ViewCells(const PoseCellParams& p, Behaviour b) : p_(p), b_(b) {}

double ViewCells::energy(double decay) const { return p_.vt_inject_energy * (30.0 - std::exp(1.2 * decay)) / 30.0; }

ViewCells::Result ViewCells::on_view_template(std::uint32_t vt, double rel_rad, const PoseCellCentre& c) {
  Result r;
  const double A = p_.vt_active_decay;
  const int N = p_.dim_xy, NT = p_.dim_th;
  const std::size_t nvt = decay_.size();
  if (vt >= nvt) {
    // A new template: a record at the current packet centre, no injection.
    x_.push_back(c.x);
    y_.push_back(c.y);
    th_.push_back(c.th);
    decay_.push_back(A);
  } else {
    // The 10 newest templates never inject; the reference computes N_vt − 10 unsigned (§8.4).
    const bool old_enough = b_.newest_wrap() ? vt < std::uint32_t(nvt) - 10u : std::int64_t(vt) < std::int64_t(nvt) - 10;
    if (old_enough) {
      if (vt == current_vt_) decay_[vt] += A;
      const double E = energy(decay_[vt]);
      if (E > 0) {
        const double dth = rel_rad * NT / (2 * kPi);
        if (b_.stale_rotation()) vt_delta_pc_th_ = dth;
        double th = th_[vt] + dth;
        if (th < 0) th += NT;
        if (th >= NT) th -= NT;
        Injection in;
        in.inject = true;
        in.energy = E;
        if (b_.truncate_injection()) {  // §8.5: truncation; a centre equal to N falls out of range
          in.x = int(x_[vt]);
          in.y = int(y_[vt]);
          in.th = int(th);
        } else {
          in.x = wrap(int(std::lround(x_[vt])), N);
          in.y = wrap(int(std::lround(y_[vt])), N);
          in.th = wrap(int(std::lround(th)), NT);
        }
        r.injection = in;
      }
    }
  }
  for (double& d : decay_) d = std::max(A, d - p_.vt_restore);
  // Fixed: the heading correction of this frame's match (0 for a new template), never stale.
  if (!b_.stale_rotation()) vt_delta_pc_th_ = rel_rad * NT / (2 * kPi);
  prev_vt_ = current_vt_;
  current_vt_ = vt;
  r.vt = current_vt_;
  r.prev_vt = prev_vt_;
  r.vt_delta_pc_th = vt_delta_pc_th_;
  return r;
}

// ---------------------------------------------------------------------------------------------
// PoseCellNetwork (FB3, §3.4)

PoseCellNetwork::PoseCellNetwork(const PoseCellParams& p, Behaviour b) : p_(p), b_(b) {
  const std::size_t n = std::size_t(p.dim_xy) * p.dim_xy * p.dim_th;
  activity_.assign(n, 0.0f);
  a_.assign(n, 0.0f);
  b2_.assign(n, 0.0f);
  c_.assign(n, 0.0f);
  activity_[index(p.dim_xy / 2, p.dim_xy / 2, p.dim_th / 2)] = 1.0f;
  centre_ = {double(p.dim_xy / 2), double(p.dim_xy / 2), double(p.dim_th / 2)};
  w_e_ = gaussian_1d(p.w_e_dim, p.w_e_var);
  w_i_ = gaussian_1d(p.w_i_dim, p.w_i_var);
  nonzero_.assign(std::size_t(p.dim_th) * 3, 0);
  layer_sum_.assign(std::size_t(p.dim_th), 0.0);
  layer_max_.assign(std::size_t(p.dim_th), 0.0f);
  layer_arg_.assign(std::size_t(p.dim_th), 0);
}

void PoseCellNetwork::for_layers(ThreadPool* pool, const std::function<void(int)>& fn) {
  if (!pool || pool->size() <= 1) {
    for (int k = 0; k < p_.dim_th; ++k) fn(k);
    return;
  }
  pool->parallel_for(std::size_t(p_.dim_th), [&](std::size_t b, std::size_t e, int) {
    for (std::size_t k = b; k < e; ++k) fn(int(k));
  });
}

void PoseCellNetwork::inject(const Injection& in) {
  if (!in.inject) return;
  if (in.x < 0 || in.x >= p_.dim_xy || in.y < 0 || in.y >= p_.dim_xy || in.th < 0 || in.th >= p_.dim_th) return;
  activity_[index(in.x, in.y, in.th)] += float(in.energy);
}

void PoseCellNetwork::conv_xy(const float* in, float* out, const std::vector<float>& w, float* rowtmp) const {
  const int N = p_.dim_xy, r = int(w.size()) / 2, taps = 2 * r + 1;
  // rowtmp: N rows of the x pass, one flag per row (as float), then a padded row of N + 2r
  // (+ 8 slack floats read by the last vector block).
  float* flags = rowtmp + std::size_t(N) * N;
  float* pad = flags + N;
  const float* wk = w.data();
  std::fill(pad + N + 2 * r, pad + N + 2 * r + 8, 0.0f);
  for (int j = 0; j < N; ++j) {
    const float* src = in + std::size_t(j) * N;
    float* dst = rowtmp + std::size_t(j) * N;
    if (!any_nonzero(src, std::size_t(N))) {
      flags[j] = 0;
      continue;
    }
    flags[j] = 1;
    // Circular padding so the taps need no index arithmetic.
    for (int d = 0; d < r; ++d) {
      pad[d] = src[wrap(d - r, N)];
      pad[N + r + d] = src[d % N];
    }
    std::memcpy(pad + r, src, std::size_t(N) * sizeof(float));
    conv_row(pad, wk, taps, dst, N);
  }
  for (int j = 0; j < N; ++j) {
    float* dst = out + std::size_t(j) * N;
    std::fill(dst, dst + N, 0.0f);
    for (int d = -r; d <= r; ++d) {
      const int jj = wrap(j + d, N);
      if (flags[jj] == 0) continue;
      axpy(dst, rowtmp + std::size_t(jj) * N, wk[d + r], std::size_t(N));
    }
  }
}

void PoseCellNetwork::attractor(ThreadPool* pool) {
  const int N = p_.dim_xy, NT = p_.dim_th;
  const std::size_t L = std::size_t(N) * N;
  unsigned char* nz_a = nonzero_.data();
  unsigned char* nz_b = nonzero_.data() + NT;
  unsigned char* nz_c = nonzero_.data() + 2 * NT;
  const int re = int(w_e_.size()) / 2, ri = int(w_i_.size()) / 2;
  // Pass 1: excitation along x and y, layer by layer (P → a_).
  for_layers(pool, [&](int k) {
    const float* src = activity_.data() + k * L;
    float* dst = a_.data() + k * L;
    if (!any_nonzero(src, L)) {
      std::fill(dst, dst + L, 0.0f);
      nz_a[k] = 0;
      return;
    }
    conv_xy(src, dst, w_e_, scratch(L + 2 * std::size_t(N) + w_e_.size() + 8));
    nz_a[k] = 1;
  });
  // Pass 2: excitation along θ (a_ → b2_ = Q = P ⊛ W_E), then the inhibition kernel along x and
  // y of Q (b2_ → c_).
  for_layers(pool, [&](int k) {
    float* q = b2_.data() + k * L;
    std::fill(q, q + L, 0.0f);
    bool any = false;
    for (int d = -re; d <= re; ++d) {
      const int kk = wrap(k + d, NT);
      if (!nz_a[kk]) continue;
      any = true;
      axpy(q, a_.data() + kk * L, w_e_[std::size_t(d + re)], L);
    }
    nz_b[k] = any;
    float* ci = c_.data() + k * L;
    if (!any) {
      std::fill(ci, ci + L, 0.0f);
      nz_c[k] = 0;
      return;
    }
    conv_xy(q, ci, w_i_, scratch(L + 2 * std::size_t(N) + w_i_.size() + 8));
    nz_c[k] = 1;
  });
  // Pass 3: P = Q − Q ⊛ W_I (the θ pass of the inhibition), global inhibition, layer sums.
  const float g = float(p_.global_inhib);
  for_layers(pool, [&](int k) {
    float* out = activity_.data() + k * L;
    const float* q = b2_.data() + k * L;
    std::memcpy(out, q, L * sizeof(float));
    for (int d = -ri; d <= ri; ++d) {
      const int kk = wrap(k + d, NT);
      if (!nz_c[kk]) continue;
      axmy(out, c_.data() + kk * L, w_i_[std::size_t(d + ri)], L);
    }
    // §3.4.3: values below g (and the negative surround) go to 0.
    layer_sum_[std::size_t(k)] = inhibit_and_sum(out, g, N, N);
  });
  // Step 4: normalise by the total, always added over layers in order.
  double total = 0;
  for (int k = 0; k < NT; ++k) total += layer_sum_[std::size_t(k)];
  if (!(total > 0)) throw std::runtime_error("pose cells: the activity vanished (sum 0 after global inhibition)");
  const float inv_total = float(1.0 / total);
  for_layers(pool, [&](int k) {
    if (layer_sum_[std::size_t(k)] == 0) return;
    scale(activity_.data() + k * L, inv_total, L);
  });
}

void PoseCellNetwork::translate_layer(float* layer, float* tmp, double di, double dj, int corner) const {
  const int N = p_.dim_xy;
  const std::size_t L = std::size_t(N) * N;
  const int si = di >= 0 ? 1 : -1, sj = dj >= 0 ? 1 : -1;
  const double wa = std::fabs(di), wb = std::fabs(dj);
  const float w00 = float((1 - wa) * (1 - wb)), w10 = float(wa * (1 - wb)), w01 = float((1 - wa) * wb), w11 = float(wa * wb);
  // tmp: a copy of the layer, then the layer with every row shifted by si along i (so that
  // shifted[j][i] = layer[j][i − si], wrapped).
  std::memcpy(tmp, layer, L * sizeof(float));
  float* shifted = tmp + L;
  for (int j = 0; j < N; ++j) {
    const float* r = tmp + std::size_t(j) * N;
    float* o = shifted + std::size_t(j) * N;
    for (int i = 0; i < N; ++i) o[i] = r[wrap(i - si, N)];
  }
  for (int j = 0; j < N; ++j) {
    const std::size_t j0 = std::size_t(j) * N, j1 = std::size_t(wrap(j - sj, N)) * N;  // rows j and j − sj
    bilinear_row(layer + j0, tmp + j0, shifted + j0, tmp + j1, shifted + j1, w00, w10, w01, w11, N);
  }
  if (corner >= 0) {
    // The reference's fold-back never adds the overflow cells [N+1][1] and [1][N+1] of the rotated
    // layer to its cell (0, 0): the two one-axis moves into the corner are lost (§8.7). The same
    // expression as the rows' with those two weights zero (the OpenCL kernel's, bit for bit).
    const int i = corner % N, j = corner / N;
    const std::size_t j0 = std::size_t(j) * N, j1 = std::size_t(wrap(j - sj, N)) * N;
    const float z = 0;
    layer[j0 + i] = w00 * tmp[j0 + i] + z * shifted[j0 + i] + z * tmp[j1 + i] + w11 * shifted[j1 + i];
  }
}

// The corner of a layer turned by q quarter turns (§3.4 step 5): the cell the motion wraps into
// along both axes, (0, 0) of the rotated layer: i = 0 when the motion's i axis is positive (q 0, 1),
// j = 0 when its j axis is (q 0, 3). Fixed by q, also when one of the two shifts is zero.
int leak_corner(int q, int N) {
  const int i = (q == 0 || q == 1) ? 0 : N - 1, j = (q == 0 || q == 3) ? 0 : N - 1;
  return j * N + i;
}

void PoseCellNetwork::translate(double v, ThreadPool* pool) {
  const int N = p_.dim_xy, NT = p_.dim_th;
  const std::size_t L = std::size_t(N) * N;
  double vc = v / p_.cell_x_size;
  double extra = 0;
  if (vc < 0) {  // §3.4.5: backwards motion is forwards motion turned by π
    vc = -vc;
    extra = kPi;
  }
  if (vc == 0) return;
  int steps = 1;
  if (vc > 1) {
    warn_once("pc_cell_x_size",
              fmt::format("pc_cell_x_size: odometry moved {:.3g} pose cells in one step (more than 1; {})", vc,
                          b_.single_step_translation() ? "the reference under-counts such motion, reproduced by --compat openratslam"
                                                       : "split into sub-steps of at most one cell"));
    if (!b_.single_step_translation()) steps = int(std::ceil(vc));
  }
  const double vs = vc / steps;
  for_layers(pool, [&](int k) {
    float* layer = activity_.data() + k * L;
    if (!any_nonzero(layer, L)) return;
    // The reference turns the layer by q quarter turns so the motion lies in the first quadrant
    // (residual r ∈ [0, π/2)), shifts it by (v cos r, v sin r) and turns it back; the net shift is
    // (Δi, Δj) = v (sin φ, cos φ), computed here from r so that cardinal directions are exact.
    double phi = k * (2 * kPi / NT) + extra;
    if (phi >= 2 * kPi) phi -= 2 * kPi;
    const int q = int(std::floor(2 * phi / kPi)) & 3;
    const double r = phi - q * (kPi / 2);
    const double a = vs * std::cos(r), b = vs * std::sin(r);
    double di = 0, dj = 0;
    switch (q) {
      case 0: di = b, dj = a; break;
      case 1: di = a, dj = -b; break;
      case 2: di = -b, dj = -a; break;
      default: di = -a, dj = b; break;
    }
    float* tmp = scratch(2 * L);
    const int corner = b_.corner_leak() ? leak_corner(q, N) : -1;
    for (int s = 0; s < steps; ++s) translate_layer(layer, tmp, di, dj, corner);
  });
}

void PoseCellNetwork::rotate(double omega, ThreadPool* pool) {
  if (omega == 0) return;
  const int N = p_.dim_xy, NT = p_.dim_th;
  const std::size_t L = std::size_t(N) * N;
  const double n = std::fabs(omega) / (2 * kPi / NT);
  double w = n - std::floor(n);
  if (w == 0) w = 1;
  const int sg = omega > 0 ? 1 : -1;
  const int s1 = sg * int(std::floor(n)), s2 = sg * int(std::ceil(n));
  const float fw = float(w), fw1 = float(1 - w);
  for_layers(pool, [&](int k) {
    const float* p1 = activity_.data() + std::size_t(wrap(k - s1, NT)) * L;
    const float* p2 = activity_.data() + std::size_t(wrap(k - s2, NT)) * L;
    blend(a_.data() + k * L, p1, p2, fw1, fw, L);
  });
  activity_.swap(a_);
}

void PoseCellNetwork::find_centre(ThreadPool* pool) {
  const int N = p_.dim_xy, NT = p_.dim_th;
  const std::size_t L = std::size_t(N) * N;
  for_layers(pool, [&](int k) {
    float m = 0;
    const std::size_t arg = first_max(activity_.data() + k * L, L, m);
    layer_max_[std::size_t(k)] = m;
    layer_arg_[std::size_t(k)] = k * L + arg;
  });
  std::size_t best = layer_arg_[0];
  float bm = layer_max_[0];
  for (int k = 1; k < NT; ++k)
    if (layer_max_[std::size_t(k)] > bm) {  // first maximum in θ-major order
      bm = layer_max_[std::size_t(k)];
      best = layer_arg_[std::size_t(k)];
    }
  const int bi = int(best % N), bj = int((best / N) % N), bk = int(best / L);
  constexpr int R = 3;  // PC_CELLS_TO_AVG, hard-coded in the reference
  double sx[2 * R + 1] = {}, sy[2 * R + 1] = {}, st[2 * R + 1] = {};
  for (int dk = -R; dk <= R; ++dk)
    for (int dj = -R; dj <= R; ++dj)
      for (int di = -R; di <= R; ++di) {
        const double v = activity_[index(wrap(bi + di, N), wrap(bj + dj, N), wrap(bk + dk, NT))];
        sx[di + R] += v;
        sy[dj + R] += v;
        st[dk + R] += v;
      }
  // Circular mean per axis (with the reference's +1 / −1, which cancels modulo the size).
  auto decode = [](const double* s, int centre, int size) {
    double ys = 0, xs = 0;
    for (int d = -R; d <= R; ++d) {
      const int idx = wrap(centre + d, size);
      const double a = 2 * kPi * (idx + 1) / size;
      ys += s[d + R] * std::sin(a);
      xs += s[d + R] * std::cos(a);
    }
    double c = std::atan2(ys, xs) * size / (2 * kPi) - 1;
    if (c < 0) c += size;
    return c;
  };
  centre_.x = decode(sx, bi, N);
  centre_.y = decode(sy, bj, N);
  centre_.th = decode(st, bk, NT);
}

void PoseCellNetwork::step(double v, double omega, ThreadPool* pool) {
  attractor(pool);
  translate(v, pool);
  rotate(omega, pool);
  find_centre(pool);
}

// ---------------------------------------------------------------------------------------------
// ExperienceDecider (FB3, §3.5)

ExperienceDecider::ExperienceDecider(const PoseCellParams& p, Behaviour b) : p_(p), b_(b) {}

double ExperienceDecider::distance(const PoseCellCentre& c, std::size_t e, double vt_delta_pc_th) const {
  auto delta = [](double a, double b, double m) {
    const double d = std::fabs(a - b);
    return std::min(d, m - d);
  };
  const double N = p_.dim_xy, NT = p_.dim_th;
  double th = c.th - vt_delta_pc_th;
  if (th < 0) th += NT;
  if (th >= NT) th -= NT;
  const double dx = delta(c.x, ex_[e].x, N), dy = delta(c.y, ex_[e].y, N), dt = delta(th, ex_[e].th, NT);
  return std::sqrt(dx * dx + dy * dy + dt * dt);
}

std::uint32_t ExperienceDecider::create(const PoseCellCentre& c, std::uint32_t vt) {
  const auto id = std::uint32_t(ex_.size());
  ex_.push_back({c.x, c.y, c.th, vt});
  if (vt_exps_.size() <= vt) vt_exps_.resize(std::size_t(vt) + 1);
  vt_exps_[vt].push_back(id);
  current_ = id;
  return id;
}

ActionResult ExperienceDecider::decide(const PoseCellCentre& c, std::uint32_t vt, std::uint32_t prev_vt, std::uint32_t vt_count,
                                       double vt_delta_pc_th) {
  ActionResult r;
  r.src = current_;
  r.vt = vt;
  r.rel_rad = vt_delta_pc_th * 2 * kPi / p_.dim_th;
  const double T = p_.exp_delta_pc_threshold;
  if (vt_count == 0) return r;
  if (vt_exps_.size() <= vt) vt_exps_.resize(std::size_t(vt) + 1);
  if (ex_.empty() || vt_exps_[vt].empty()) {
    r.dst = create(c, vt);
    r.action = Action::CreateNode;
    return r;
  }
  if (distance(c, current_, vt_delta_pc_th) > T || vt != prev_vt) {
    std::int64_t best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::uint32_t e : vt_exps_[vt]) {
      if (e == current_) continue;
      const double d = distance(c, e, vt_delta_pc_th);
      if (d < best_d) {
        best_d = d;
        best = e;
      }
    }
    if (best >= 0 && best_d < T) {
      current_ = std::uint32_t(best);
      r.dst = current_;
      r.action = Action::CreateEdge;
    } else {
      r.dst = create(c, vt);
      r.action = Action::CreateNode;
    }
  }
  return r;
}

}  // namespace adequa::ratslam
