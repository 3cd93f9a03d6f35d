// HOOFR-SLAM's OpenCL kernels (algorithms/hoofr/opencl/): per kernel, the device time from
// OpenCL profiling events and the host wall time of the same launch (each launch waited for),
// averaged per iteration, beside the scalar CPU code on the same inputs. Counters are in ms:
// <kernel>_dev_ms and <kernel>_wall_ms. On POCL (every development and CI machine here) the
// "device" is the same CPU, so these figures measure correctness overhead and launch cost, not
// GPU speed; select a real GPU with the platform file's unit "device" (harness/units/opencl.hpp).
// Input: the shared KITTI sample's stereo pair when present, else a rendered street at 1241x376;
// Map processing: a drifting loop of 100 or 1000 keyframes.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "algorithms/hoofr/matching.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/pose_graph.hpp"
#include "algorithms/hoofr/records.hpp"
#include "algorithms/hoofr/vocabulary.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/data/synth/render.hpp"
#include "harness/units/unit.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#endif

using namespace adequa;
using namespace adequa::hoofr;

#ifdef ADEQUA_HAVE_OPENCL
namespace {
const std::filesystem::path kSample = std::filesystem::path(ADEQUA_SOURCE_DIR) / "../shared/data/kitti00-sample";

std::pair<cv::Mat, cv::Mat> stereo_pair() {
  static const auto p = [] {
    cv::Mat l = cv::imread((kSample / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
    cv::Mat r = cv::imread((kSample / "image_1/000000.png").string(), cv::IMREAD_GRAYSCALE);
    if (!l.empty() && !r.empty()) return std::make_pair(l, r);
    const synthworld::World world(synthworld::WorldParams{});
    const synthworld::PinholeCamera cam;
    auto [cl, cr] = synthworld::stereo_cameras(world.route().pose(world.start_s()), 0.537, 1.65);
    return std::make_pair(synthworld::render(world, cam, cl, {}), synthworld::render(world, cam, cr, {}));
  }();
  return p;
}

struct Env {
  std::vector<std::unique_ptr<Unit>> units;
  adequa::ocl::OpenClUnit* unit = nullptr;
  std::unique_ptr<hoofr::ocl::Kernels> k;
  double build_ms = 0;
};
Env* env() {
  static Env e;
  static bool done = false;
  if (!done) {
    done = true;
    if (adequa::ocl::list_devices().empty()) return nullptr;
    e.units = UnitRegistry::instance().make_units(Platform::local_default(true));
    for (auto& u : e.units)
      if (u->kind() == "opencl") e.unit = dynamic_cast<adequa::ocl::OpenClUnit*>(u.get());
    e.k = std::make_unique<hoofr::ocl::Kernels>(*e.unit);
    const json d = e.unit->describe();
    for (const auto& b : d["builds"]) e.build_ms += b["build_ms"].get<double>();
    // Lazy compilation of every kernel before any timing (hoofr.md §7).
    hoofr::ocl::warm_up(*e.k, ExtractorOptions{}, default_pairs());
    e.k->sync_each = true;
  }
  return e.unit ? &e : nullptr;
}

// Adds the per-kernel device and wall times of one iteration to the running sums.
void accumulate(const hoofr::ocl::Kernels::Times& t, std::map<std::string, double>& sums) {
  for (const auto& [name, ns] : t.device_ns) sums[name + "_dev_ms"] += double(ns) * 1e-6;
  for (const auto& [name, ns] : t.wall_ns) sums[name + "_wall_ms"] += double(ns) * 1e-6;
  sums["total_dev_ms"] += double(t.total_device_ns) * 1e-6;
}
void report(benchmark::State& s, const std::map<std::string, double>& sums) {
  for (const auto& [k, v] : sums) s.counters[k] = benchmark::Counter(v, benchmark::Counter::kAvgIterations);
}
#define ENV_OR_SKIP()                                              \
  Env* e = env();                                                  \
  if (!e) {                                                        \
    state.SkipWithError("no OpenCL device on this machine");       \
    return;                                                        \
  }

void BM_Ocl_Extract(benchmark::State& state) {
  ENV_OR_SKIP();
  hoofr::ocl::OclExtractor x(*e->k, ExtractorOptions{}, default_pairs());
  const cv::Mat img = stereo_pair().first;
  e->k->collect();
  std::map<std::string, double> sums;
  std::size_t n = 0;
  for (auto _ : state) {
    n = x.extract(img).size();
    accumulate(e->k->collect(), sums);
  }
  report(state, sums);
  state.counters["keypoints"] = double(n);
  state.counters["program_build_ms"] = e->build_ms;
}
BENCHMARK(BM_Ocl_Extract)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Cpu_Extract(benchmark::State& state) {
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const cv::Mat img = stereo_pair().first;
  for (auto _ : state) benchmark::DoNotOptimize(x.extract(img));
}
BENCHMARK(BM_Cpu_Extract)->Unit(benchmark::kMillisecond)->UseRealTime();

struct StereoInputs {
  FeatureSet l, r;
  hoofr::ocl::DevBuf dl, dr, il, ir;
};
StereoInputs& stereo_inputs(Env& e) {
  static StereoInputs s;
  static bool done = false;
  if (!done) {
    done = true;
    const HoofrExtractor x(ExtractorOptions{}, default_pairs());
    const auto [li, ri] = stereo_pair();
    s.l = x.extract(li);
    s.r = x.extract(ri);
    auto up = [&](const std::vector<std::byte>& b, hoofr::ocl::DevBuf& d) {
      d.ensure(e.k->context(), b.size());
      e.k->write(d.get(), 0, b.size(), b.data());
    };
    std::vector<std::byte> lb(feature_bytes(s.l.size())), rb(feature_bytes(s.r.size()));
    pack_features(s.l, lb);
    pack_features(s.r, rb);
    up(lb, s.dl);
    up(rb, s.dr);
    up(pack_image(0, 0, li), s.il);
    up(pack_image(0, 0, ri), s.ir);
  }
  return s;
}

void BM_Ocl_StereoMatch(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  hoofr::ocl::OclMatcher m(*e->k);
  const cv::Mat li = stereo_pair().first;
  std::map<std::string, double> sums;
  std::size_t n = 0;
  for (auto _ : state) {
    n = m.stereo(in.dl.get(), int(in.l.size()), in.dr.get(), int(in.r.size()), in.il.get(), sizeof(ImageHeader), in.ir.get(), sizeof(ImageHeader),
                 li.cols, li.rows, 718.856, StereoOptions{})
            .size();
    accumulate(e->k->collect(), sums);
  }
  report(state, sums);
  state.counters["matches"] = double(n);
}
BENCHMARK(BM_Ocl_StereoMatch)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Cpu_StereoMatch(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  const auto [li, ri] = stereo_pair();
  for (auto _ : state) benchmark::DoNotOptimize(match_stereo(in.l, in.r, li, ri, 718.856, StereoOptions{}));
}
BENCHMARK(BM_Cpu_StereoMatch)->Unit(benchmark::kMillisecond)->UseRealTime();

// Brute force (relocalisation, loop verification) and the grid-restricted tracking search:
// left features of the pair against its right features.
void BM_Ocl_HammingMatch(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  hoofr::ocl::OclMatcher m(*e->k);
  std::vector<cv::Point2f> pos;
  for (const Keypoint& k : in.l.keypoints) pos.emplace_back(k.x - 10.f, k.y);
  std::map<std::string, double> sums;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m.bruteforce(in.l.descriptors, in.dr.get(), 4 + 4 * in.r.size(), int(in.r.size()), MatchOptions{}));
    benchmark::DoNotOptimize(m.grid(in.l.descriptors, pos, in.r, in.dr.get(), 4 + 4 * in.r.size(), 40, MatchOptions{}));
    accumulate(e->k->collect(), sums);
  }
  report(state, sums);
}
BENCHMARK(BM_Ocl_HammingMatch)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Cpu_HammingMatch(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  std::vector<cv::Point2f> pos;
  for (const Keypoint& k : in.l.keypoints) pos.emplace_back(k.x - 10.f, k.y);
  const FeatureGrid grid(in.r.keypoints, in.r.width, in.r.height, 40);
  for (auto _ : state) {
    benchmark::DoNotOptimize(match_bruteforce(in.l.descriptors, in.r.descriptors, MatchOptions{}));
    benchmark::DoNotOptimize(match_grid(in.l.descriptors, pos, in.r, grid, MatchOptions{}));
  }
}
BENCHMARK(BM_Cpu_HammingMatch)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Ocl_VocabularyScore(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  static const Vocabulary voc = Vocabulary::load(default_vocabulary_path());
  hoofr::ocl::OclVocabulary v(*e->k, voc, default_vocabulary_path());
  std::map<std::string, double> sums;
  for (auto _ : state) {
    benchmark::DoNotOptimize(v.transform(in.l.descriptors));
    accumulate(e->k->collect(), sums);
  }
  report(state, sums);
}
BENCHMARK(BM_Ocl_VocabularyScore)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Cpu_VocabularyScore(benchmark::State& state) {
  ENV_OR_SKIP();
  StereoInputs& in = stereo_inputs(*e);
  static const Vocabulary voc = Vocabulary::load(default_vocabulary_path());
  for (auto _ : state) benchmark::DoNotOptimize(voc.transform(in.l.descriptors));
}
BENCHMARK(BM_Cpu_VocabularyScore)->Unit(benchmark::kMillisecond)->UseRealTime();

// Map processing (OclPoseGraph) on a drifting circular loop of N keyframes with one loop edge:
// per iteration the drifted poses are set, the pose graph optimised (device conversions around
// the host's Ceres solve) and its residuals evaluated on the device. Counters: pg_params_*,
// pg_poses_* and pg_residuals_* (the kernels), optimise_ms (device conversions, transfers and
// the host's Ceres solve).
struct PoseGraphInput {
  std::vector<Eigen::Isometry3d> est;
  std::vector<PoseGraphEdge> edges;
};
PoseGraphInput pose_graph_input(int n) {
  PoseGraphInput g;
  std::vector<Eigen::Isometry3d> truth;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(0.3 * n * std::cos(a), 0.0, 0.3 * n * std::sin(a));
    p.linear() = Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    truth.push_back(p);
  }
  const Eigen::Isometry3d bias(Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitY()));
  g.est.push_back(truth[0]);
  for (int i = 1; i < n; ++i) {
    const Eigen::Isometry3d z = truth[std::size_t(i - 1)].inverse() * truth[std::size_t(i)];
    g.edges.push_back({i - 1, i, z, 1.0, false});
    g.est.push_back(g.est.back() * z * bias);
  }
  g.edges.push_back({0, n - 1, truth[0].inverse() * truth[std::size_t(n - 1)], 1.0, true});
  return g;
}

void BM_Ocl_MapProcessing(benchmark::State& state) {
  ENV_OR_SKIP();
  if (!e->k->fp64()) {
    state.SkipWithError("device without cl_khr_fp64");
    return;
  }
  const PoseGraphInput in = pose_graph_input(int(state.range(0)));
  hoofr::ocl::warm_up_pose_graph(*e->k);
  e->k->collect();
  std::map<std::string, double> sums;
  for (auto _ : state) {
    // Building the resident graph (one small write a keyframe, spread over the run in the
    // block) is not timed.
    state.PauseTiming();
    hoofr::ocl::OclPoseGraph g(*e->k);
    for (std::size_t i = 0; i < in.est.size(); ++i) g.set_vertex(int(i), in.est[i]);
    for (const auto& ed : in.edges) g.add_edge(ed);
    e->k->collect();
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const PoseGraphSummary s = g.optimise(PoseGraphOptions{});
    sums["optimise_ms"] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(g.residuals(PoseGraphOptions{}));
    accumulate(e->k->collect(), sums);
  }
  report(state, sums);
  state.counters["keyframes"] = double(in.est.size());
}
BENCHMARK(BM_Ocl_MapProcessing)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond)->UseRealTime();

// The cpu block's work on the same graph: optimise_pose_graph (conversions and Ceres) and the
// residuals of every edge (edge_residual).
void BM_Cpu_MapProcessing(benchmark::State& state) {
  const PoseGraphInput in = pose_graph_input(int(state.range(0)));
  double res_ms = 0;
  for (auto _ : state) {
    std::vector<Eigen::Isometry3d> p = in.est;
    benchmark::DoNotOptimize(optimise_pose_graph(p, in.edges));
    const auto t0 = std::chrono::steady_clock::now();
    double c = 0;
    for (const auto& ed : in.edges) c += edge_residual(p[std::size_t(ed.i)], p[std::size_t(ed.j)], ed.z).squaredNorm();
    benchmark::DoNotOptimize(c);
    res_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["residuals_ms"] = benchmark::Counter(res_ms, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_Cpu_MapProcessing)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
#endif

BENCHMARK_MAIN();
