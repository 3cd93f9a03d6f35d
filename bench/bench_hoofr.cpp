// HOOFR benchmarks (hoofr.md, issue 5 targets):
//  - extraction of 2000 features at 1241x376, HOOFR versus OpenCV ORB with the same budget,
//    single-threaded, in one run (BM_Extract_Hoofr / BM_Extract_Orb; the ratio is printed as a
//    counter of BM_Extract_Ratio);
//  - one whole stereo frame (both extractions, mapping, loop detection when due) through the
//    HOOFR-SLAM graph (BM_StereoFrame), target <= 33 ms;
//  - the 1000-frame rendered two-lap sequence: accuracy, loop closures and CPU time per block
//    (BM_RenderedLoopSequence, one iteration of a few minutes).
// Images: the shared KITTI sample when present, else a rendered texture of the same size.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/dataset.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/util/json.hpp"

using namespace adequa::hoofr;

namespace {
const std::filesystem::path kSample = std::filesystem::path(ADEQUA_SOURCE_DIR) / "../shared/data/kitti00-sample";

cv::Mat test_image() {
  static const cv::Mat img = [] {
    cv::Mat m = cv::imread((kSample / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
    if (!m.empty()) return m;
    std::mt19937 rng(1);
    m = cv::Mat(376, 1241, CV_8UC1, cv::Scalar(128));
    for (int i = 0; i < 3000; ++i)
      cv::circle(m, {int(rng() % 1241), int(rng() % 376)}, int(3 + rng() % 20), cv::Scalar(double(rng() % 256)), cv::FILLED);
    return m;
  }();
  return img;
}

void BM_Extract_Hoofr(benchmark::State& st) {
  cv::setNumThreads(1);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const cv::Mat img = test_image();
  std::size_t n = 0;
  for (auto _ : st) {
    FeatureSet f = x.extract(img);
    n = f.size();
    benchmark::DoNotOptimize(f.descriptors.data());
  }
  st.counters["keypoints"] = double(n);
}
BENCHMARK(BM_Extract_Hoofr)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_Extract_Orb(benchmark::State& st) {
  cv::setNumThreads(1);
  auto orb = cv::ORB::create(2000, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
  const cv::Mat img = test_image();
  std::size_t n = 0;
  for (auto _ : st) {
    std::vector<cv::KeyPoint> k;
    cv::Mat d;
    orb->detectAndCompute(img, cv::noArray(), k, d);
    n = k.size();
    benchmark::DoNotOptimize(d.data);
  }
  st.counters["keypoints"] = double(n);
}
BENCHMARK(BM_Extract_Orb)->Unit(benchmark::kMillisecond)->MinTime(1.0);

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

// Both extractors alternately in the same loop, so that machine load affects both alike:
// counter hoofr_over_orb = time(HOOFR) / time(ORB), in CPU time of this thread (on a shared
// 2-core machine wall time mostly measures the other processes); *_wall_ms for comparison.
void BM_Extract_Ratio(benchmark::State& st) {
  cv::setNumThreads(1);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  auto orb = cv::ORB::create(2000, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
  const cv::Mat img = test_image();
  double th = 0, to = 0, wh = 0, wo = 0;
  for (auto _ : st) {
    const double c0 = thread_cpu_ms();
    auto t0 = std::chrono::steady_clock::now();
    FeatureSet f = x.extract(img);
    auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_ms();
    std::vector<cv::KeyPoint> k;
    cv::Mat d;
    orb->detectAndCompute(img, cv::noArray(), k, d);
    auto t2 = std::chrono::steady_clock::now();
    const double c2 = thread_cpu_ms();
    th += c1 - c0;
    to += c2 - c1;
    wh += std::chrono::duration<double, std::milli>(t1 - t0).count();
    wo += std::chrono::duration<double, std::milli>(t2 - t1).count();
    benchmark::DoNotOptimize(f.descriptors.data());
  }
  const double n = double(st.iterations());
  st.counters["hoofr_ms"] = th / n;
  st.counters["orb_ms"] = to / n;
  st.counters["hoofr_over_orb"] = th / to;
  st.counters["hoofr_wall_ms"] = wh / n;
  st.counters["orb_wall_ms"] = wo / n;
}
BENCHMARK(BM_Extract_Ratio)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// A stereo frame through the whole graph: a dataset of one real stereo pair (KITTI frame 0)
// repeated, so that every frame extracts both images, matches stereo, tracks and (every 10th
// frame) creates a keyframe and queries the vocabulary.
class RepeatDataset final : public adequa::Dataset {
 public:
  RepeatDataset(cv::Mat l, cv::Mat r, std::size_t n) : l_(std::move(l)), r_(std::move(r)), n_(n) {}
  std::string kind() const override { return "kitti"; }
  std::string path() const override { return "repeat"; }
  std::size_t size() const override { return n_; }
  adequa::Frame frame(std::size_t i) const override {
    adequa::Frame f;
    f.index = std::int64_t(i);
    f.timestamp = 0.1 * double(i);
    f.left = l_;
    f.right = r_;
    return f;
  }
  std::optional<adequa::StereoCalibration> calibration() const override {
    adequa::StereoCalibration c;
    c.fx = c.fy = 718.856;
    c.cx = 607.1928;
    c.cy = 185.2157;
    c.baseline = 386.1448 / 718.856;
    return c;
  }

 private:
  cv::Mat l_, r_;
  std::size_t n_;
};

void stereo_frame(benchmark::State& st, const char* kind) {
  cv::setNumThreads(1);
  cv::Mat l = cv::imread((kSample / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
  cv::Mat r = cv::imread((kSample / "image_1/000000.png").string(), cv::IMREAD_GRAYSCALE);
  if (l.empty() || r.empty()) {
    st.SkipWithError("KITTI sample absent");
    return;
  }
  const std::int64_t frames = 30;
  double total_ms = 0;
  for (auto _ : st) {
    auto ds = std::make_shared<RepeatDataset>(l, r, std::size_t(frames));
    HoofrSlam alg(HoofrOptions{}, ds);  // loads the vocabulary: not timed below
    auto t0 = std::chrono::steady_clock::now();
    run_graph_inline(alg, DriverOptions{.kind = kind, .threads = 2});
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(alg.log().frames.size());
  }
  st.counters["ms_per_frame"] = total_ms / double(st.iterations() * frames);
}
void BM_StereoFrame_Cpu(benchmark::State& st) { stereo_frame(st, "cpu"); }
void BM_StereoFrame_CpuPool(benchmark::State& st) { stereo_frame(st, "cpu_pool"); }
BENCHMARK(BM_StereoFrame_Cpu)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_StereoFrame_CpuPool)->Unit(benchmark::kMillisecond)->Iterations(2);

// Wraps every block of an Algorithm to add up the CPU time of its process() calls (this
// thread's CPU clock: the inline driver runs every block on one thread).
struct BlockTimes {
  std::map<std::string, double> ms;
  std::map<std::string, std::int64_t> calls;
  std::map<std::string, double> wall_ms;  // host clock, pool workers' share included
};
class TimedBlock final : public adequa::BlockImpl {
 public:
  TimedBlock(std::unique_ptr<adequa::BlockImpl> b, std::string id, BlockTimes* t) : b_(std::move(b)), id_(std::move(id)), t_(t) {}
  void prepare(adequa::BlockContext& c) override { b_->prepare(c); }
  void process(adequa::BlockContext& c) override {
    const double t0 = thread_cpu_ms();
    const auto w0 = std::chrono::steady_clock::now();
    b_->process(c);
    t_->ms[id_] += thread_cpu_ms() - t0;
    t_->wall_ms[id_] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count();
    ++t_->calls[id_];
  }

 private:
  std::unique_ptr<adequa::BlockImpl> b_;
  std::string id_;
  BlockTimes* t_;
};
class TimedAlgorithm final : public adequa::Algorithm {
 public:
  TimedAlgorithm(HoofrSlam& a, BlockTimes* t) : a_(a), t_(t) {}
  const adequa::Graph& graph() const override { return a_.graph(); }
  std::int64_t frames_available() const override { return a_.frames_available(); }
  void begin_run(int r) override { a_.begin_run(r); }
  std::unique_ptr<adequa::BlockImpl> make_block(const adequa::BlockSpec& b, adequa::Unit& u) override {
    return std::make_unique<TimedBlock>(a_.make_block(b, u), b.id, t_);
  }

 private:
  HoofrSlam& a_;
  BlockTimes* t_;
};

// Issue 5's accuracy run and the 33 ms frame budget on it: a rendered 1000-frame, two-lap stereo
// street at 1241x376 (`adequa dataset synth --kind stereo --frames 1000 --laps 2 --seed 3`;
// rendered into a temporary folder, or taken from $ADEQUA_HOOFR_LOOP_DATASET when set), run once
// through the graph: Arg 0 on one thread (`cpu`), Arg 1 `cpu_pool` on 2 threads (left and right
// extraction side by side, the blocks' data-parallel loops over the pool). Counters: KITTI t_err
// (%) and r_err (deg/100 m), ATE (% of path), loop closures with precision and recall against the
// renderer's revisits, the keyframe ratio, the CPU time per frame of every block (amortised over
// all frames; on 2 threads a block's CPU time on its own thread) and in total, and the wall time
// per frame of the whole graph (ms_frame_wall, PNG decoding included) and of the algorithm's
// blocks alone (ms_frame_wall_blocks: the 33 ms budget's frame).
void BM_RenderedLoopSequence(benchmark::State& st) {
  const bool pool = st.range(0) != 0;
  cv::setNumThreads(1);
  std::filesystem::path dir;
  bool temporary = false;
  if (const char* env = std::getenv("ADEQUA_HOOFR_LOOP_DATASET")) {
    dir = env;
  } else {
    dir = std::filesystem::temp_directory_path() / ("bench_hoofr_loop_" + std::to_string(::getpid()));
    adequa::synthworld::SynthOptions so;
    so.kind = adequa::synthworld::RigKind::Stereo;
    so.frames = 1000;
    so.laps = 2;
    so.seed = 3;
    so.progress = false;
    adequa::synthworld::generate_dataset(so, dir);
    temporary = true;
  }
  const adequa::json meta = adequa::load_json_file(dir / "meta.json");
  for (auto _ : st) {
    std::shared_ptr<const adequa::Dataset> ds = adequa::open_dataset(dir.string());
    HoofrSlam alg(HoofrOptions{}, ds);
    BlockTimes times;
    TimedAlgorithm timed(alg, &times);
    const auto w0 = std::chrono::steady_clock::now();
    run_graph_inline(timed, pool ? DriverOptions{.kind = "cpu_pool", .threads = 2} : DriverOptions{});
    const double wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0).count();
    const auto& frames = alg.log().frames;
    const double n = double(frames.size());
    std::vector<Eigen::Isometry3d> gt;
    int keyframes = 0;
    for (const FramePose& p : frames) {
      gt.push_back(alg.log().ground_truth.at(p.frame));
      keyframes += p.new_keyframe;
    }
    const TrajectoryMetrics m = evaluate_trajectory(gt, alg.trajectory());
    std::vector<std::int64_t> revisits;
    for (const auto& v : meta["revisits"]) revisits.push_back(v["frame"].get<std::int64_t>());
    std::vector<LoopPair> lp;
    const adequa::json s = alg.summary();
    for (const LoopCandidate& l : alg.log().loops)
      lp.push_back({alg.log().keyframe_frame.at(l.query), alg.log().keyframe_frame.at(l.match), pose_from_array(l.z)});
    const LoopEvaluation le = evaluate_loops(lp, gt, revisits);
    st.counters["frames"] = n;
    st.counters["keyframe_ratio"] = keyframes / n;
    st.counters["kitti_t_err_pct"] = m.kitti_t_err;
    st.counters["kitti_r_err_deg100m"] = m.kitti_r_err;
    st.counters["ate_pct"] = m.ate_percent;
    st.counters["ate_m"] = m.ate_rmse;
    st.counters["loops"] = le.detections;
    st.counters["loop_precision"] = le.precision;
    st.counters["loop_recall"] = le.recall;
    st.counters["lost"] = s["lost_frames"].get<double>();
    double total = 0;
    for (const auto& [id, ms] : times.ms) {
      st.counters["ms_" + id] = ms / n;
      if (id != "source" && id != "sink") total += ms;
    }
    st.counters["ms_frame_blocks"] = total / n;  // extraction x2 + mapping + loop + map processing
    st.counters["ms_frame_wall"] = wall_ms / n;
    // The budget's frame: both extractions, mapping, loop detection and map processing, wall
    // clock (on cpu_pool the blocks' data-parallel loops run on both cores), without the
    // dataset's PNG decoding (Source) and the output collection (Sink).
    st.counters["ms_frame_wall_blocks"] = (wall_ms - times.wall_ms["source"] - times.wall_ms["sink"]) / n;
  }
  st.SetLabel(pool ? "cpu_pool(2)" : "cpu");
  if (temporary) std::filesystem::remove_all(dir);
}
BENCHMARK(BM_RenderedLoopSequence)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);
}  // namespace

BENCHMARK_MAIN();
