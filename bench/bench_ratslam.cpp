// RatSLAM per-block costs (issue 4): template comparison against the number of learnt templates
// (100, 1000, 5000, 20000; cpu and cpu_pool), per-block frame time FB1–FB5 against the map size,
// the pose-cell step per frame, and a whole frame at 5000 templates. Targets: ≤ 0.5 µs per
// template, pose cells ≤ 0.2 ms per frame, the whole frame ≥ 5× faster than the issue's reference
// figures (BM_WholeFrame's counters; the same-run ratio to BM_RefWholeFrame is reported too).
// Templates are patch-normalised views of random smooth images (New College preset: 60×10,
// panoramic, 12 shifts); the query is a perturbed copy of the middle template, so half the store
// is searched before a good bound exists.
//
// "Reference style" (BM_Ref*): the reference implementation's structure written out here from
// ratslam.md (not its code) so the ratios come from one run on one machine — double-precision
// templates copied by value per comparison with the per-row early exit (§2.2, §8.13); the pose
// cells as sparse 3-D scatters of the 7³ and 5³ kernels per active cell, layer rotations by
// quarter turns around a padded bilinear shift, and a full arg-max scan (§3.4); relaxation of
// exp_loops passes on frames with an action (§4.3, §8.21).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numbers>
#include <memory>
#include <random>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/params.hpp"
#include "algorithms/ratslam/pose_cells.hpp"
#include "harness/units/thread_pool.hpp"

namespace {
using namespace adequa;
using namespace adequa::ratslam;

const Config& nc() {
  static Config c = load_config("new_college", "");
  return c;
}

// A random image of 600×150 smooth blobs, preprocessed like a New College panorama.
std::vector<float> random_view(const LocalView& lv, std::mt19937& rng, double& mean) {
  static std::vector<std::uint8_t> img(600 * 150);
  std::uniform_int_distribution<int> u(0, 255);
  std::vector<int> coarse(60 * 15);
  for (int& c : coarse) c = u(rng);
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 600; ++x) img[y * 600 + x] = std::uint8_t(coarse[(y / 10) * 60 + x / 10]);
  std::vector<float> v(600);
  mean = lv.preprocess(img.data(), 600, 150, 600, v.data());
  return v;
}

struct Store {
  LocalView lv{nc().lv, nc().behaviour};
  std::vector<float> query;
  double query_mean = 0;
};

Store& store_of(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<Store>> stores;
  auto& s = stores[n];
  if (!s) {
    s = std::make_unique<Store>();
    std::mt19937 rng(11);
    for (std::size_t i = 0; i < n; ++i) {
      double m;
      auto v = random_view(s->lv, rng, m);
      s->lv.store().add(v.data(), float(m));
    }
    const float* mid = s->lv.store().data(n / 2);
    s->query.assign(mid, mid + 600);
    std::normal_distribution<float> g(0, 0.02f);
    double m = 0;
    for (float& x : s->query) m += (x = std::clamp(x + g(rng), 0.0f, 1.0f));
    s->query_mean = m / 600;
  }
  return *s;
}

ThreadPool& pool() {
  static ThreadPool p(2);
  return p;
}

void BM_TemplateCompare(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  const bool par = st.range(1) != 0;
  Store& s = store_of(n);
  for (auto _ : st) {
    TemplateMatch m = s.lv.compare(s.query.data(), s.query_mean, par ? &pool() : nullptr);
    benchmark::DoNotOptimize(m);
  }
  st.SetItemsProcessed(std::int64_t(st.iterations()) * std::int64_t(n));
  st.counters["ns_per_template"] = benchmark::Counter(double(n) * 1e-9, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.SetLabel(par ? "cpu_pool(2)" : "cpu");
}
BENCHMARK(BM_TemplateCompare)->ArgsProduct({{100, 1000, 5000, 20000}, {0, 1}})->Unit(benchmark::kMicrosecond);

// FB1 per frame: preprocess (crop, block means, 5×5 patch normalisation) + compare + decision.
void BM_FB1_Frame(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  const bool par = st.range(1) != 0;
  Store& s = store_of(n);
  std::vector<std::uint8_t> img(600 * 150);
  std::mt19937 rng(5);
  for (auto& p : img) p = std::uint8_t(rng() & 255);
  std::vector<float> view(600);
  for (auto _ : st) {
    const double mu = s.lv.preprocess(img.data(), 600, 150, 600, view.data());
    TemplateMatch m = s.lv.compare(view.data(), mu, par ? &pool() : nullptr);
    benchmark::DoNotOptimize(m);
  }
  st.SetLabel(par ? "cpu_pool(2)" : "cpu");
}
BENCHMARK(BM_FB1_Frame)->ArgsProduct({{100, 1000, 5000, 20000}, {0, 1}})->Unit(benchmark::kMicrosecond);

// FB2 per frame: the view-cell records (decay restore over all of them).
void BM_FB2_Frame(benchmark::State& st) {
  const std::uint32_t n = std::uint32_t(st.range(0));
  ViewCells vc(nc().pc, nc().behaviour);
  for (std::uint32_t i = 0; i < n; ++i) vc.on_view_template(i, 0, {double(i % 30), 3, 4});
  std::uint32_t k = 0;
  for (auto _ : st) {
    auto r = vc.on_view_template((k++ * 7919u) % n, 0.1, {5, 5, 5});
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_FB2_Frame)->Arg(100)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

// FB3 per frame: the pose-cell step (attractor, path integration, centre) with an injection
// every third frame; independent of the number of templates.
void BM_PoseCellStep(benchmark::State& st) {
  const bool par = st.range(0) != 0;
  PoseCellNetwork net(nc().pc, nc().behaviour);
  for (int i = 0; i < 20; ++i) net.step(0.2, 0.02, nullptr);
  int f = 0;
  for (auto _ : st) {
    if (++f % 3 == 0) net.inject({true, int(net.centre().x) % 30, int(net.centre().y) % 30, int(net.centre().th) % 36, 0.1});
    net.step(0.2, 0.05, par ? &pool() : nullptr);
    benchmark::DoNotOptimize(net.centre());
  }
  st.SetLabel(par ? "cpu_pool(2)" : "cpu");
}
BENCHMARK(BM_PoseCellStep)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// A map of n experiences along a noisy loop with n links (n − 1 in sequence, 1 closure).
ExperienceMap make_map(std::size_t n, const Config& c) {
  ExperienceMap m(c.em, c.behaviour);
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 0.01);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265 * double(i) / double(n);
    m.add_experience({30 * std::cos(a) + g(rng), 30 * std::sin(a) + g(rng), a + 1.5708});
    if (i > 0) m.add_link({std::uint32_t(i - 1), std::uint32_t(i), 60 * 3.14159 / double(n), 0.01, 2 * 3.14159 / double(n), 1});
  }
  m.add_link({std::uint32_t(n - 1), 0, 60 * 3.14159 / double(n), 0.01, 2 * 3.14159 / double(n), 1});
  return m;
}

// FB5 per action frame: relaxation (100 loops for New College) over n experiences + n links.
void BM_FB5_Relax(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  ExperienceMap m = make_map(n, nc());
  for (auto _ : st) {
    m.relax();
    benchmark::DoNotOptimize(m.experiences().data());
  }
  st.counters["ns_per_exp_link_loop"] = benchmark::Counter(double(2 * n) * nc().em.loops * 1e-9,
                                                           benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FB5_Relax)->Arg(100)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

// FB5 in the default behaviour, per loop-closure frame: the direct fixed-point solve
// (ExperienceMap::settle → relax_to_fixed_point) after one closure that does not fit (0.5 m off),
// on the settled map of n experiences + n links. Frames without a closure cost a check of the new
// links only.
void BM_FB5_Direct(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  ExperienceMap base = make_map(n, nc());
  base.settle();
  const Experience& a = base.experiences()[n / 4];
  const Experience& b = base.experiences()[3 * n / 4];
  const double dx = b.x - a.x + 0.5, dy = b.y - a.y;
  const Link closure{std::uint32_t(n / 4), std::uint32_t(3 * n / 4), std::hypot(dx, dy), std::atan2(dy, dx) - a.th, b.th - a.th + 0.02, 1};
  std::uint64_t solves = 0;
  for (auto _ : st) {
    st.PauseTiming();
    ExperienceMap m = base;
    m.add_link(closure);
    st.ResumeTiming();
    solves += std::uint64_t(m.settle());
    benchmark::DoNotOptimize(m.experiences().data());
  }
  st.counters["solves_per_iteration"] = double(solves) / double(st.iterations());
  st.counters["ns_per_exp_link"] = benchmark::Counter(double(2 * n + 1) * 1e-9, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FB5_Direct)->Arg(100)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

// FB4 per frame: odometry integration, and the Dijkstra plan that runs once per goal.
void BM_FB4_Integrate(benchmark::State& st) {
  OdometryAccumulator acc(nc().em, nc().behaviour);
  for (auto _ : st) {
    acc.integrate(2.0, 0.1, 0.1);
    benchmark::DoNotOptimize(acc.accumulated());
  }
}
BENCHMARK(BM_FB4_Integrate);

void BM_FB4_PlanToGoal(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  ExperienceMap m = make_map(n, nc());
  MapView v{m.experiences(), m.links(), 0};
  for (auto _ : st) {
    GoalPlanner p;
    p.add_goal(v, m.experiences()[n / 2].x, m.experiences()[n / 2].y);
    p.update(v, 0);
    benchmark::DoNotOptimize(p.state());
  }
}
BENCHMARK(BM_FB4_PlanToGoal)->Arg(100)->Arg(1000)->Arg(5000)->Arg(20000)->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------------------------
// Reference style (see the header comment).

// §2.2 in doubles, every template copied by value before it is compared (§8.13).
struct RefLocalView {
  int X = 60, Y = 10, step = 5;
  double threshold = 0.054;
  std::vector<std::vector<double>> templates;
  std::vector<double> means;
  void compare(const std::vector<double>& v, double mean, int& id, int& offset, double& error) const {
    double best = 1e300;
    id = -1;
    offset = 0;
    for (std::size_t n = 0; n < templates.size(); ++n) {
      const std::vector<double> t = templates[n];  // the reference's by-value loop variable
      if (std::fabs(mean - means[n]) > threshold + 0.005) continue;
      for (int o = 0; o < X; o += step) {
        double d = 0;
        bool out = false;
        for (int y = 0; y < Y && !out; ++y) {
          const double* vr = v.data() + y * X;
          const double* tr = t.data() + y * X;
          for (int x = 0; x < X - o; ++x) d += std::fabs(vr[x] - tr[x + o]);
          for (int x = X - o; x < X; ++x) d += std::fabs(vr[x] - tr[x + o - X]);
          out = d > best;
        }
        if (!out && d < best) {
          best = d;
          id = int(n);
          offset = o;
        }
      }
    }
    error = best / (X * Y);
  }
};

RefLocalView& ref_store_of(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<RefLocalView>> stores;
  auto& r = stores[n];
  if (!r) {
    r = std::make_unique<RefLocalView>();
    const Store& s = store_of(n);
    for (std::size_t i = 0; i < n; ++i) {
      const float* t = s.lv.store().data(i);
      r->templates.emplace_back(t, t + 600);
      r->means.push_back(s.lv.store().means[i]);
    }
  }
  return *r;
}

// §3.4 as the reference structures it, in doubles.
struct RefPoseCells {
  int N = 30, NT = 36;
  std::vector<double> P, E, I, tmp, pad, rot;
  std::vector<double> we, wi;  // 7³ and 5³ kernels
  double cx = 15, cy = 15, cth = 18;
  RefPoseCells() {
    P.assign(std::size_t(N) * N * NT, 0.0);
    P[idx(N / 2, N / 2, NT / 2)] = 1;
    auto kernel = [](int dim, double sigma) {
      std::vector<double> w(std::size_t(dim) * dim * dim);
      const int r = dim / 2;
      double sum = 0;
      for (int k = 0; k < dim; ++k)
        for (int j = 0; j < dim; ++j)
          for (int i = 0; i < dim; ++i)
            sum += w[std::size_t((k * dim + j) * dim + i)] =
                std::exp(-((i - r) * (i - r) + (j - r) * (j - r) + (k - r) * (k - r)) / (2 * sigma * sigma));
      for (double& x : w) x /= sum;
      return w;
    };
    we = kernel(7, 1);
    wi = kernel(5, 2);
  }
  std::size_t idx(int i, int j, int k) const { return (std::size_t(k) * N + j) * N + i; }
  static int wrap(int i, int n) { return ((i % n) + n) % n; }
  // Sparse scatter: every non-zero cell spreads over the D³ kernel (§7: nnz·343, nnz'·125).
  void scatter(const std::vector<double>& in, std::vector<double>& out, const std::vector<double>& w, int dim) const {
    std::fill(out.begin(), out.end(), 0.0);
    const int r = dim / 2;
    for (int k = 0; k < NT; ++k)
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
          const double v = in[idx(i, j, k)];
          if (v == 0) continue;
          for (int dk = 0; dk < dim; ++dk)
            for (int dj = 0; dj < dim; ++dj)
              for (int di = 0; di < dim; ++di)
                out[idx(wrap(i + di - r, N), wrap(j + dj - r, N), wrap(k + dk - r, NT))] +=
                    v * w[std::size_t((dk * dim + dj) * dim + di)];
        }
  }
  // One layer turned by a quarter turn: out(i, j) = in(j, N − 1 − i).
  void rot90(const double* in, double* out) const {
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) out[j * N + i] = in[i * N + (N - 1 - j)];
  }
  void step(double v, double omega) {
    E.resize(P.size());
    I.resize(P.size());
    scatter(P, E, we, 7);
    scatter(E, I, wi, 5);
    double total = 0;
    for (std::size_t c = 0; c < P.size(); ++c) {
      P[c] = std::max(E[c] - I[c] - 2e-5, 0.0);
      total += P[c];
    }
    for (double& x : P) x /= total;
    // Translation: per layer, q quarter turns, a bilinear shift in an (N+2)² zero-padded buffer,
    // the overflow folded back, and q turns back (§3.4.5).
    const std::size_t L = std::size_t(N) * N;
    tmp.resize(L);
    rot.resize(L);
    pad.assign(std::size_t(N + 2) * (N + 2), 0.0);
    for (int k = 0; k < NT; ++k) {
      double* layer = P.data() + k * L;
      const double phi = k * 2 * std::numbers::pi / NT;
      const int q = int(std::floor(2 * phi / std::numbers::pi));
      const double res = phi - q * std::numbers::pi / 2, a = v * std::cos(res), b = v * std::sin(res);
      std::memcpy(tmp.data(), layer, L * sizeof(double));
      for (int t = 0; t < q; ++t) {
        rot90(tmp.data(), rot.data());
        tmp.swap(rot);
      }
      std::fill(pad.begin(), pad.end(), 0.0);
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
          const double x = tmp[j * N + i];
          pad[std::size_t((j + 1) * (N + 2) + i + 1)] += x * (1 - a) * (1 - b);
          pad[std::size_t((j + 1) * (N + 2) + i + 2)] += x * a * (1 - b);
          pad[std::size_t((j + 2) * (N + 2) + i + 1)] += x * (1 - a) * b;
          pad[std::size_t((j + 2) * (N + 2) + i + 2)] += x * a * b;
        }
      for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) tmp[j * N + i] = pad[std::size_t((j + 1) * (N + 2) + i + 1)];
      for (int i = 0; i < N; ++i) tmp[i] += pad[std::size_t((N + 1) * (N + 2) + i + 1)];
      for (int j = 0; j < N; ++j) tmp[j * N] += pad[std::size_t((j + 1) * (N + 2) + N + 1)];
      for (int t = 0; t < (4 - q) % 4; ++t) {
        rot90(tmp.data(), rot.data());
        tmp.swap(rot);
      }
      std::memcpy(layer, tmp.data(), L * sizeof(double));
    }
    // Rotation (§3.4.6).
    if (omega != 0) {
      const double n = std::fabs(omega) / (2 * std::numbers::pi / NT);
      double w = n - std::floor(n);
      if (w == 0) w = 1;
      const int sg = omega > 0 ? 1 : -1, s1 = sg * int(std::floor(n)), s2 = sg * int(std::ceil(n));
      for (int k = 0; k < NT; ++k) {
        const double* p1 = P.data() + std::size_t(wrap(k - s1, NT)) * L;
        const double* p2 = P.data() + std::size_t(wrap(k - s2, NT)) * L;
        for (std::size_t c = 0; c < L; ++c) E[k * L + c] = (1 - w) * p1[c] + w * p2[c];
      }
      P.swap(E);
    }
    // find_best: the arg-max over all cells, the 7×7×7 box's marginals, circular means (§3.4.7).
    std::size_t best = 0;
    for (std::size_t c = 1; c < P.size(); ++c)
      if (P[c] > P[best]) best = c;
    const int bi = int(best % N), bj = int((best / N) % N), bk = int(best / L);
    double sx[7] = {}, sy[7] = {}, st[7] = {};
    for (int dk = -3; dk <= 3; ++dk)
      for (int dj = -3; dj <= 3; ++dj)
        for (int di = -3; di <= 3; ++di) {
          const double x = P[idx(wrap(bi + di, N), wrap(bj + dj, N), wrap(bk + dk, NT))];
          sx[di + 3] += x;
          sy[dj + 3] += x;
          st[dk + 3] += x;
        }
    auto decode = [](const double* sm, int c, int size) {
      double ys = 0, xs = 0;
      for (int d = -3; d <= 3; ++d) {
        const double a = 2 * std::numbers::pi * (wrap(c + d, size) + 1) / size;
        ys += sm[d + 3] * std::sin(a);
        xs += sm[d + 3] * std::cos(a);
      }
      return std::atan2(ys, xs) * size / (2 * std::numbers::pi) - 1;
    };
    cx = decode(sx, bi, N);
    cy = decode(sy, bj, N);
    cth = decode(st, bk, NT);
  }
};

void BM_RefTemplateCompare(benchmark::State& st) {
  const std::size_t n = std::size_t(st.range(0));
  RefLocalView& r = ref_store_of(n);
  const Store& s = store_of(n);
  const std::vector<double> q(s.query.begin(), s.query.end());
  for (auto _ : st) {
    int id, off;
    double err;
    r.compare(q, s.query_mean, id, off, err);
    benchmark::DoNotOptimize(id);
  }
  st.counters["ns_per_template"] = benchmark::Counter(double(n) * 1e-9, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.SetLabel("reference style");
}
BENCHMARK(BM_RefTemplateCompare)->Arg(1000)->Arg(5000)->Unit(benchmark::kMicrosecond);

void BM_RefPoseCellStep(benchmark::State& st) {
  RefPoseCells net;
  for (int i = 0; i < 20; ++i) net.step(0.2, 0.02);
  int f = 0;
  for (auto _ : st) {
    if (++f % 3 == 0) net.P[net.idx(int(net.cx) % 30, int(net.cy) % 30, int(net.cth) % 36)] += 0.1;
    net.step(0.2, 0.05);
    benchmark::DoNotOptimize(net.cx);
  }
  st.SetLabel("reference style");
}
BENCHMARK(BM_RefPoseCellStep)->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------------------------
// A whole frame at 5000 templates (FB1 preprocess + compare, FB2, FB3, FB4, FB5) over 400 frames
// of a scripted action stream like the measured run's (ratslam.md §7.1: an action on 27% of the
// frames; one in 16 actions a CREATE_EDGE to a random experience of the map's first half with the
// motion (0.3 m, 0.3 m, 0.02 rad) — so it disagrees with the map by up to tens of metres and up
// to π in heading, a stress case — the rest CREATE_NODE), on a map of 5000 experiences and 5000
// links. This seed gives 3 loop closures in the 400 frames.
// Ours: the default behaviour (every frame: ExperienceMap::settle, the direct fixed-point solve
// when a new link does not fit); reference style: exp_loops passes on every action frame. Both
// maps start from the same relaxed state.
// The issue's target is against the reference's published costs (ratslam.md §7.1, issue 4), summed
// over this script frame by frame: FB1 0.20 ms + 2.65 µs × 5000 templates = 13.45 ms, pose cells
// 0.9 ms, and on action frames the map 1.3 µs × (experiences + links) after the action (10 000
// at the start): the counter issue_reference_ms (17.93 ms per frame for this script), the target
// (÷ 5) target_ms (3.59 ms), and speedup_vs_issue_reference = issue figure / our measured CPU time
// per frame (≥ 5 is the target).
struct FrameScript {
  std::vector<ActionResult> actions;
  std::vector<Accumulated> motion;
};
const FrameScript& frame_script(std::size_t frames, std::size_t map_size) {
  static FrameScript s = [&] {
    FrameScript f;
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(0, 1);
    std::uint32_t next = std::uint32_t(map_size), current = std::uint32_t(map_size - 1);
    for (std::size_t i = 0; i < frames; ++i) {
      ActionResult a;
      Accumulated m{0.3, 0.05, 0.1, 1};
      if (u(rng) < 0.27) {
        if (u(rng) < 1.0 / 16) {
          a.action = Action::CreateEdge;
          a.src = current;
          a.dst = std::uint32_t(u(rng) * double(map_size / 2));
          m = {0.3, 0.3, 0.02, 1};
          current = a.dst;
        } else {
          a.action = Action::CreateNode;
          a.src = current;
          a.dst = current = next++;
        }
      }
      f.actions.push_back(a);
      f.motion.push_back(m);
    }
    return f;
  }();
  return s;
}
const ExperienceMap& settled_map(std::size_t n) {
  static ExperienceMap m = [&] {
    ExperienceMap x = make_map(n, nc());
    x.settle();  // the default behaviour's relaxation: its fixed point
    return x;
  }();
  return m;
}

constexpr std::size_t kFrameTemplates = 5000, kScriptFrames = 400;

void BM_WholeFrame(benchmark::State& st) {
  const bool par = st.range(0) != 0;
  Store& s = store_of(kFrameTemplates);
  std::vector<std::uint8_t> img(600 * 150);
  std::mt19937 rng(5);
  for (auto& p : img) p = std::uint8_t(rng() & 255);
  std::vector<float> view(600);
  ViewCells vc(nc().pc, nc().behaviour);
  for (std::uint32_t i = 0; i < kFrameTemplates; ++i) vc.on_view_template(i, 0, {double(i % 30), 3, 4});
  PoseCellNetwork net(nc().pc, nc().behaviour);
  OdometryAccumulator acc(nc().em, nc().behaviour);
  ExperienceMap map = settled_map(kFrameTemplates);
  const FrameScript& script = frame_script(kScriptFrames, kFrameTemplates);
  std::size_t f = 0;
  long solves = 0;
  double issue_ms = 0;  // the issue's reference figures summed over the frames run
  for (auto _ : st) {
    s.lv.preprocess(img.data(), 600, 150, 600, view.data());
    TemplateMatch m = s.lv.compare(s.query.data(), s.query_mean, par ? &pool() : nullptr);
    auto r = vc.on_view_template(std::uint32_t(m.id), m.rel_rad, net.centre());
    net.inject(r.injection);
    net.step(0.2, 0.05, par ? &pool() : nullptr);
    acc.integrate(2.0, 0.1, 0.1);
    map.apply(script.actions[f], script.motion[f], std::int64_t(f));
    solves += map.settle();
    issue_ms += 0.20 + 2.65e-3 * double(kFrameTemplates) + 0.9;
    if (script.actions[f].action != Action::None) issue_ms += 1.3e-3 * double(map.experiences().size() + map.links().size());
    benchmark::DoNotOptimize(net.centre());
    f = (f + 1) % script.actions.size();
  }
  const double frames = double(st.iterations());
  st.counters["direct_solves_per_frame"] = double(solves) / frames;
  st.counters["fallback_passes"] = double(map.relax_stats().fallback_passes);
  st.counters["loop_closures"] = double(map.loop_closures() - settled_map(kFrameTemplates).loop_closures());
  st.counters["issue_reference_ms"] = issue_ms / frames;
  st.counters["target_ms"] = issue_ms / frames / 5;
  // (issue figure per frame) × frames / measured seconds: the speed-up over the issue's figures.
  st.counters["speedup_vs_issue_reference"] = benchmark::Counter(issue_ms / frames * 1e-3, benchmark::Counter::kIsIterationInvariantRate);
  st.SetLabel(par ? "cpu_pool(2)" : "cpu");
}
BENCHMARK(BM_WholeFrame)->Arg(0)->Arg(1)->Iterations(kScriptFrames)->Unit(benchmark::kMicrosecond);

// FB5 alone over the same script: the default's direct solve (0), the reference schedule (−1),
// and the iterative relax_while_moving (the default before the direct solve) against its settling
// tolerance in µm (1 = kRelaxTolerance). Counters: passes (or solves) per frame.
void BM_FB5_Script(benchmark::State& st) {
  const bool direct = st.range(0) == 0;
  const double tol = double(st.range(0)) * 1e-6;
  ExperienceMap map = settled_map(kFrameTemplates);
  const FrameScript& script = frame_script(kScriptFrames, kFrameTemplates);
  std::size_t f = 0;
  long passes = 0, solves = 0;
  for (auto _ : st) {
    map.apply(script.actions[f], script.motion[f], std::int64_t(f));
    if (direct) {
      solves += map.settle();
    } else if (tol < 0) {
      if (script.actions[f].action != Action::None) {
        map.relax();
        passes += nc().em.loops;
      }
    } else {
      passes += map.relax_while_moving(tol);
    }
    f = (f + 1) % script.actions.size();
  }
  st.counters["relax_passes_per_frame"] = double(passes + std::int64_t(map.relax_stats().fallback_passes)) / double(st.iterations());
  st.counters["direct_solves_per_frame"] = double(solves) / double(st.iterations());
  st.counters["loop_closures"] = double(map.loop_closures() - settled_map(kFrameTemplates).loop_closures());
  st.SetLabel(direct ? "direct (default)" : tol < 0 ? "reference schedule" : "iterative");
}
BENCHMARK(BM_FB5_Script)->Arg(0)->Arg(-1)->Arg(1)->Arg(100)->Arg(1000)->Iterations(kScriptFrames)->Unit(benchmark::kMicrosecond);

void BM_RefWholeFrame(benchmark::State& st) {
  Store& s = store_of(kFrameTemplates);
  RefLocalView& ref = ref_store_of(kFrameTemplates);
  const std::vector<double> q(s.query.begin(), s.query.end());
  std::vector<std::uint8_t> img(600 * 150);
  std::mt19937 rng(5);
  for (auto& p : img) p = std::uint8_t(rng() & 255);
  std::vector<float> view(600);
  ViewCells vc(nc().pc, nc().behaviour);
  for (std::uint32_t i = 0; i < kFrameTemplates; ++i) vc.on_view_template(i, 0, {double(i % 30), 3, 4});
  RefPoseCells net;
  OdometryAccumulator acc(nc().em, nc().behaviour);
  ExperienceMap map = settled_map(kFrameTemplates);
  const FrameScript& script = frame_script(kScriptFrames, kFrameTemplates);
  std::size_t f = 0;
  for (auto _ : st) {
    s.lv.preprocess(img.data(), 600, 150, 600, view.data());  // (the same preprocessing: not compared)
    int id, off;
    double err;
    ref.compare(q, s.query_mean, id, off, err);
    auto r = vc.on_view_template(std::uint32_t(id), 0, {net.cx, net.cy, net.cth});
    if (r.injection.inject) net.P[net.idx(r.injection.x % 30, r.injection.y % 30, r.injection.th % 36)] += r.injection.energy;
    net.step(0.2, 0.05);
    acc.integrate(2.0, 0.1, 0.1);
    map.apply(script.actions[f], script.motion[f], std::int64_t(f));
    if (script.actions[f].action != Action::None) map.relax();
    benchmark::DoNotOptimize(net.cx);
    f = (f + 1) % script.actions.size();
  }
  st.SetLabel("reference style");
}
BENCHMARK(BM_RefWholeFrame)->Iterations(kScriptFrames)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
