// Speed of the synthetic dataset generator: the target is at least 10 stereo frames (pairs) per
// second at 1241x376 on the 2-core reference machine, PNG encoding included.
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>

#include "harness/data/io.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/data/synth/render.hpp"
#include "harness/data/synth/world.hpp"

using namespace adequa;
using namespace adequa::synthworld;

namespace {
const World& world() {
  static World w([] {
    WorldParams p;
    p.seed = 3;
    return p;
  }());
  return w;
}
}  // namespace

static void BM_WorldBuild(benchmark::State& st) {
  for (auto _ : st) {
    WorldParams p;
    p.seed = 3;
    World w(p);
    benchmark::DoNotOptimize(w.boxes().size());
  }
}
BENCHMARK(BM_WorldBuild)->Unit(benchmark::kMillisecond);

// One stereo pair rendered (both images), frames spread along the route.
static void BM_RenderStereoPair(benchmark::State& st) {
  const World& w = world();
  PinholeCamera cam;
  RenderOptions opt;
  int i = 0;
  for (auto _ : st) {
    PlanarPose v = w.route().pose(w.start_s() + 7.3 * i++);
    auto [l, r] = stereo_cameras(v, 0.537, 1.65);
    cv::Mat a = render(w, cam, l, opt), b = render(w, cam, r, opt);
    benchmark::DoNotOptimize(a.data);
    benchmark::DoNotOptimize(b.data);
  }
  st.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderStereoPair)->Unit(benchmark::kMillisecond)->UseRealTime();

// A stereo pair rendered and PNG-encoded, as the generator does per frame.
static void BM_StereoPairWithPng(benchmark::State& st) {
  const World& w = world();
  PinholeCamera cam;
  RenderOptions opt;
  int i = 0;
  for (auto _ : st) {
    PlanarPose v = w.route().pose(w.start_s() + 7.3 * i++);
    auto [l, r] = stereo_cameras(v, 0.537, 1.65);
    std::string a = encode_png(render(w, cam, l, opt)), b = encode_png(render(w, cam, r, opt));
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
  st.counters["pairs_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StereoPairWithPng)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same on one thread: its CPU time is the whole work per pair, independent of machine load
// (on an idle 2-core machine the threaded rate is up to twice 1000 / this time).
static void BM_StereoPairWithPng1Thread(benchmark::State& st) {
  int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  BM_StereoPairWithPng(st);
  cv::setNumThreads(threads);
}
BENCHMARK(BM_StereoPairWithPng1Thread)->Unit(benchmark::kMillisecond);

static void BM_RenderPanorama(benchmark::State& st) {
  const World& w = world();
  CylinderCamera cam;
  RenderOptions opt;
  int i = 0;
  for (auto _ : st) {
    PlanarPose v = w.route().pose(w.start_s() + 0.2 * i++);
    cv::Mat a = render(w, cam, CameraPose{v.x, v.y, 1.5, v.yaw}, opt);
    benchmark::DoNotOptimize(a.data);
  }
  st.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderPanorama)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
