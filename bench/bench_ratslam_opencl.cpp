// RatSLAM's device kernels (issue 8) on the machine's OpenCL device — POCL on the CPU here, so
// these figures measure correctness overhead (launches, queue round trips, the cost of running
// the kernels on the same cores as everything else), not GPU speed. Per kernel: the device time
// from OpenCL profiling events (counter device_us, per iteration) and the host wall time (the
// benchmark's real time, which includes the launch, the wait and any read-back).
// Sizes: New College's 60×10 panoramic templates, 12 shifts, at 1000 and 5000 templates; the
// 30×30×36 pose-cell grid; maps of 500 and 2000 experiences (FB4's path search, FB5's relaxation). Select a real GPU with the
// platform file's unit "device" ({"platform": "NVIDIA", "device": 0}); this program takes the
// first device, or ADEQUA_OPENCL_PLATFORM / ADEQUA_OPENCL_DEVICE (index or name substring).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/messages.hpp"
#include "algorithms/ratslam/params.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/ratslam/opencl/device_blocks.hpp"
#include "harness/units/opencl.hpp"
#endif

#ifdef ADEQUA_HAVE_OPENCL
namespace {
using namespace adequa;
using namespace adequa::ratslam;
using namespace adequa::ratslam::opencl;

const Config& nc() {
  static Config c = load_config("new_college", "");
  return c;
}

json selection_from_env(const char* var) {
  const char* v = std::getenv(var);
  if (!v || !*v) return json();
  char* end = nullptr;
  long i = std::strtol(v, &end, 10);
  if (end && *end == 0) return json(i);
  return json(std::string(v));
}

OpenClUnit* unit() {
  static std::unique_ptr<Unit> u = [] {
    std::unique_ptr<Unit> r;
    if (ocl::list_devices().empty()) return r;
    UnitSpec s{"ocl0", "opencl", "ocl0", 1, 0, 0, json{{"platform", selection_from_env("ADEQUA_OPENCL_PLATFORM")},
                                                     {"device", selection_from_env("ADEQUA_OPENCL_DEVICE")}}};
    if (s.device["platform"].is_null()) s.device.erase("platform");
    if (s.device["device"].is_null()) s.device.erase("device");
    auto mem = std::make_shared<ocl::DeviceMemory>("ocl0", std::make_shared<ocl::Device>(s.device, "ocl0"));
    r = std::make_unique<ocl::OpenClUnit>(s, mem);
    return r;
  }();
  return static_cast<OpenClUnit*>(u.get());
}

// The device the figures come from, in the benchmark's context header.
const int kContext = [] {
  auto d = ocl::list_devices();
  benchmark::AddCustomContext("opencl_device", d.empty() ? "none" : d.front().platform_name + " / " + d.front().device_name);
  return 0;
}();

#define NEED_DEVICE(state)                              \
  OpenClUnit* u = unit();                               \
  if (!u) {                                             \
    state.SkipWithError("no OpenCL device on this machine"); \
    return;                                             \
  }

// A 600×150 image of smooth random blobs, as an image message (ImageHeader + pixels).
std::vector<std::byte> image_message(unsigned seed) {
  const int w = 600, h = 150;
  std::mt19937 rng(seed);
  std::vector<double> bx(12), by(12), bv(12);
  for (int k = 0; k < 12; ++k) bx[k] = rng() % w, by[k] = rng() % h, bv[k] = 60 + rng() % 160;
  std::vector<std::byte> m(sizeof(ImageHeader) + std::size_t(w) * h);
  ImageHeader hd{w, h, 0, 0};
  std::memcpy(m.data(), &hd, sizeof hd);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 40;
      for (int k = 0; k < 12; ++k) v += bv[k] * std::exp(-((x - bx[k]) * (x - bx[k]) + (y - by[k]) * (y - by[k])) / 900.0);
      m[sizeof hd + std::size_t(y) * w + x] = std::byte(std::min(255, int(v)));
    }
  return m;
}

// The cpu's templates for n random images (the device store is loaded with them).
struct Store {
  std::vector<float> pixels, means;
};
const Store& store(std::size_t n) {
  static std::map<std::size_t, Store> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  LocalView lv(nc().lv, nc().behaviour);
  std::vector<float> view(600);
  Store s;
  // Variants of 50 images (column shifts), so the store is large without rendering n images.
  for (std::size_t i = 0; i < n; ++i) {
    auto img = image_message(unsigned(i % 50));
    const std::uint8_t* px = reinterpret_cast<const std::uint8_t*>(img.data() + sizeof(ImageHeader));
    std::vector<std::uint8_t> shifted(600 * 150);
    const int sh = int(i / 50) % 600;
    for (int y = 0; y < 150; ++y)
      for (int x = 0; x < 600; ++x) shifted[std::size_t(y) * 600 + x] = px[std::size_t(y) * 600 + (x + sh) % 600];
    const double mean = lv.preprocess(shifted.data(), 600, 150, 600, view.data());
    s.pixels.insert(s.pixels.end(), view.begin(), view.end());
    s.means.push_back(float(mean));
  }
  return cache.emplace(n, std::move(s)).first->second;
}

void finish(benchmark::State& state, OpenClUnit& u, std::int64_t device_ns) {
  state.counters["device_us"] = benchmark::Counter(double(device_ns) / 1e3, benchmark::Counter::kAvgIterations);
  (void)u;
}

void BM_LvPreprocess(benchmark::State& state) {
  NEED_DEVICE(state);
  LocalViewDevice lv(*u, nc().lv, nc().behaviour);
  auto img = image_message(1);
  DeviceArray image;
  image.reserve(*u, img.size());
  write_bytes(*u, image.mem(), 0, img.size(), img.data());
  lv.enqueue_preprocess(image.mem());
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    lv.enqueue_preprocess(image.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_LvPreprocess)->UseRealTime()->Unit(benchmark::kMicrosecond);

// lv_compare (a work group per template, all 12 shifts) and lv_select (the best of n on the
// device) for n templates.
void BM_LvCompare(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  LocalViewDevice lv(*u, nc().lv, nc().behaviour);
  const Store& s = store(n);
  lv.load_store(s.pixels, s.means);
  auto img = image_message(7);
  DeviceArray image;
  image.reserve(*u, img.size());
  write_bytes(*u, image.mem(), 0, img.size(), img.data());
  lv.enqueue_preprocess(image.mem());
  lv.enqueue_compare();
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    lv.enqueue_compare();
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
  state.counters["us_per_template"] = benchmark::Counter(double(ns) / 1e3 / double(n), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_LvCompare)->Arg(1000)->Arg(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

void BM_LvSelect(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  // Without the read-back the host's store size stays n: a learnt view overwrites slot n.
  LocalViewDevice lv(*u, nc().lv, nc().behaviour);
  const Store& s = store(n);
  lv.load_store(s.pixels, s.means);
  auto img = image_message(7);
  DeviceArray image, match;
  image.reserve(*u, img.size());
  match.reserve(*u, sizeof(ViewMatchMsg));
  write_bytes(*u, image.mem(), 0, img.size(), img.data());
  lv.enqueue_preprocess(image.mem());
  lv.enqueue_compare();
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    lv.enqueue_select(match.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_LvSelect)->Arg(1000)->Arg(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

// The whole FB1 frame on the device (preprocess, compare, select, the 32-byte read-back).
void BM_LvFrame(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  LocalViewDevice lv(*u, nc().lv, nc().behaviour);
  const Store& s = store(n);
  auto img = image_message(7);
  DeviceArray image, match;
  image.reserve(*u, img.size());
  match.reserve(*u, sizeof(ViewMatchMsg));
  write_bytes(*u, image.mem(), 0, img.size(), img.data());
  std::int64_t ns = 0;
  for (auto _ : state) {
    state.PauseTiming();
    lv.load_store(s.pixels, s.means);  // keep n templates (each frame learns one)
    u->finish_and_collect_ns();
    state.ResumeTiming();
    lv.process(image.mem(), match.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_LvFrame)->Arg(1000)->Arg(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

// FB2: one view event and the decay of n records.
void BM_VcFrame(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  ViewCellsDevice vc(*u, nc().pc, nc().behaviour);
  DeviceArray match, inject;
  match.reserve(*u, sizeof(ViewMatchMsg));
  inject.reserve(*u, sizeof(InjectMsg));
  for (std::size_t i = 0; i < n; ++i) {
    ViewMatchMsg m;
    m.vt = std::uint32_t(i);
    write_bytes(*u, match.mem(), 0, sizeof m, &m);
    vc.process(match.mem(), nullptr, inject.mem());
  }
  u->finish_and_collect_ns();
  ViewMatchMsg m;
  m.vt = std::uint32_t(n / 2);
  write_bytes(*u, match.mem(), 0, sizeof m, &m);
  std::int64_t ns = 0;
  for (auto _ : state) {
    vc.process(match.mem(), nullptr, inject.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_VcFrame)->Arg(1000)->Arg(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

// FB3 on the 30×30×36 grid, after 50 steps so that the packet has its usual spread.
struct Pc {
  std::unique_ptr<PoseCellsDevice> dev;
  explicit Pc(OpenClUnit& u) : dev(std::make_unique<PoseCellsDevice>(u, nc().pc, nc().behaviour)) {
    for (int i = 0; i < 50; ++i) dev->step(0.3, 0.05);
    u.finish_and_collect_ns();
  }
};
template <class F>
void pc_bench(benchmark::State& state, F f) {
  NEED_DEVICE(state);
  Pc pc(*u);
  std::int64_t ns = 0;
  for (auto _ : state) {
    f(*pc.dev);
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
void BM_PcAttractor(benchmark::State& s) { pc_bench(s, [](PoseCellsDevice& d) { d.enqueue_attractor(); }); }
void BM_PcTranslate(benchmark::State& s) { pc_bench(s, [](PoseCellsDevice& d) { d.enqueue_translate(0.3); }); }
void BM_PcRotate(benchmark::State& s) { pc_bench(s, [](PoseCellsDevice& d) { d.enqueue_rotate(0.05); }); }
void BM_PcFindCentre(benchmark::State& s) {
  pc_bench(s, [](PoseCellsDevice& d) {
    d.enqueue_find_centre();
    d.read_centre();
  });
}
void BM_PcStep(benchmark::State& s) { pc_bench(s, [](PoseCellsDevice& d) { d.step(0.3, 0.05); }); }
BENCHMARK(BM_PcAttractor)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcTranslate)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcRotate)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcFindCentre)->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcStep)->UseRealTime()->Unit(benchmark::kMicrosecond);

// FB5: exp_loops = 100 Jacobi iterations on a chain of n experiences with a
// closing link every 50.
void BM_MapRelax(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  std::vector<Experience> nodes;
  std::vector<Link> links;
  for (std::size_t i = 0; i < n; ++i) nodes.push_back({double(i) * 0.2, 0.01 * double(i % 7), 0.001 * double(i), std::uint32_t(i), std::int64_t(i)});
  for (std::size_t i = 0; i + 1 < n; ++i) links.push_back({std::uint32_t(i), std::uint32_t(i + 1), 0.2, 0.0, 0.0, 0.1});
  for (std::size_t i = 50; i < n; i += 50) links.push_back({std::uint32_t(i), std::uint32_t(i - 50), 10.0, 3.14, 0.0, 5.0});
  ExperienceMapParams p = nc().em;
  MapDevice m(*u, p, nc().behaviour);
  if (state.range(1) == 0) m.set_single_group_limit(0);  // two launches per iteration
  m.load(nodes, links);
  m.enqueue_relax();
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    m.enqueue_relax();
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
  state.counters["loops"] = p.loops;
}
// Second argument: 1 = one work group for all iterations (what maps below 16·256 nodes + links
// use), 0 = two launches per iteration.
BENCHMARK(BM_MapRelax)->Args({500, 1})->Args({2000, 1})->Args({2000, 0})->UseRealTime()->Unit(benchmark::kMicrosecond);

// FB4 (§4.1, §4.5). The map: a chain of n experiences (link times 0.05–0.5 s) with a revisit
// link every 50 experiences back to the one 50 earlier (as a second lap would make), random
// times so that shortest paths are unique.
struct PlanMap {
  std::vector<Experience> nodes;
  std::vector<Link> links;
};
PlanMap plan_map(std::size_t n) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> t(0.05, 0.5);
  PlanMap m;
  for (std::size_t i = 0; i < n; ++i) m.nodes.push_back({double(i) * 0.15, 0.01 * double(i % 7), 0.0, std::uint32_t(i), std::int64_t(i)});
  for (std::size_t i = 0; i + 1 < n; ++i) m.links.push_back({std::uint32_t(i), std::uint32_t(i + 1), 0.15, 0.0, 0.0, t(rng)});
  for (std::size_t i = 50; i < n; i += 50) m.links.push_back({std::uint32_t(i), std::uint32_t(i - 50), 0.5, 0.0, 0.0, t(rng)});
  return m;
}

// One odometry step on the device (one work-item): em_integrate.
void BM_MapIntegrate(benchmark::State& state) {
  NEED_DEVICE(state);
  MapUpdateDevice m(*u, nc().em, nc().behaviour);
  DeviceArray odom, acc, pose;
  const OdomMsg od{1.0, 0.1, 0.1, 1, 0};
  odom.reserve(*u, sizeof od);
  acc.reserve(*u, sizeof(AccumulatedMsg));
  pose.reserve(*u, sizeof(PoseMsg));
  write_bytes(*u, odom.mem(), 0, sizeof od, &od);
  m.enqueue_integrate(odom.mem(), nullptr, acc.mem(), pose.mem());
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    m.enqueue_integrate(odom.mem(), nullptr, acc.mem(), pose.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_MapIntegrate)->UseRealTime()->Unit(benchmark::kMicrosecond);

// Shortest paths from the newest experience over the device graph (Bellman–Ford, double-
// buffered), distance of the oldest read back. Second argument: 1 = one work group for the whole
// search (what the block uses below 16·256 nodes + arcs; forced here), 0 = one launch per
// iteration over the whole device, the change flags read every 8 iterations.
void BM_MapShortestPaths(benchmark::State& state) {
  NEED_DEVICE(state);
  const auto n = std::size_t(state.range(0));
  const PlanMap pm = plan_map(n);
  MapUpdateDevice m(*u, nc().em, nc().behaviour);
  m.set_single_group_limit(state.range(1) ? SIZE_MAX : 0);
  m.load_graph(n, pm.links);
  int iterations = m.shortest_paths(std::uint32_t(n - 1));
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    iterations = m.shortest_paths(std::uint32_t(n - 1));
    benchmark::DoNotOptimize(m.read_distance(0));
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_MapShortestPaths)->Args({500, 1})->Args({2000, 1})->Args({2000, 0})->UseRealTime()->Unit(benchmark::kMicrosecond);

// The cpu's Dijkstra (GoalPlanner::shortest_paths, Boost.Graph) on the same maps, for comparison.
void BM_MapDijkstraCpu(benchmark::State& state) {
  const auto n = std::size_t(state.range(0));
  const PlanMap pm = plan_map(n);
  std::vector<double> dist;
  std::vector<std::int64_t> pred;
  for (auto _ : state) {
    GoalPlanner::shortest_paths(MapView{pm.nodes, pm.links, std::uint32_t(n - 1)}, std::uint32_t(n - 1), dist, pred);
    benchmark::DoNotOptimize(dist.data());
  }
}
BENCHMARK(BM_MapDijkstraCpu)->Arg(500)->Arg(2000)->UseRealTime()->Unit(benchmark::kMicrosecond);

// add_goal's nearest node (a one-group reduction) and the waypoint walk (one work-item, along
// the path from the oldest experience to the newest) on a map of 2000 experiences.
void BM_MapNearestAndWaypoint(benchmark::State& state) {
  NEED_DEVICE(state);
  const std::size_t n = 2000;
  const PlanMap pm = plan_map(n);
  MapUpdateDevice m(*u, nc().em, nc().behaviour);
  DeviceArray nodes, nav;
  nodes.reserve(*u, n * sizeof(Experience));
  nav.reserve(*u, sizeof(NavMsg));
  write_bytes(*u, nodes.mem(), 0, n * sizeof(Experience), pm.nodes.data());
  m.load_graph(n, pm.links);
  m.shortest_paths(std::uint32_t(n - 1));
  u->finish_and_collect_ns();
  std::int64_t ns = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m.nearest(nodes.mem(), n, std::uint32_t(n / 2)));
    m.enqueue_waypoint(nodes.mem(), n, n, 0, std::uint32_t(n - 1), nav.mem());
    ns += u->finish_and_collect_ns();
  }
  finish(state, *u, ns);
}
BENCHMARK(BM_MapNearestAndWaypoint)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace
#endif

BENCHMARK_MAIN();
