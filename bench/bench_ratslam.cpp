// RatSLAM per-block costs (issue 4): template comparison against the number of learnt templates
// (100, 1000, 5000, 20000; cpu and cpu_pool), per-block frame time FB1–FB5 against the map size,
// and the pose-cell step per frame. Targets: ≤ 0.5 µs per template, pose cells ≤ 0.2 ms per frame.
// Templates are patch-normalised views of random smooth images (New College preset: 60×10,
// panoramic, 12 shifts); the query is a perturbed copy of the middle template, so half the store
// is searched before a good bound exists.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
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

}  // namespace

BENCHMARK_MAIN();
