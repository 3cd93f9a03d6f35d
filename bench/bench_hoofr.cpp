// HOOFR benchmarks (hoofr.md, issue 5 targets):
//  - extraction of 2000 features at 1241x376, HOOFR versus OpenCV ORB with the same budget,
//    single-threaded, in one run (BM_Extract_Hoofr / BM_Extract_Orb; the ratio is printed as a
//    counter of BM_Extract_Ratio);
//  - one whole stereo frame (both extractions, mapping, loop detection when due) through the
//    HOOFR-SLAM graph (BM_StereoFrame), target <= 33 ms.
// Images: the shared KITTI sample when present, else a rendered texture of the same size.
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/driver.hpp"
#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/dataset.hpp"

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

// Both extractors alternately in the same loop, so that machine load affects both alike:
// counter hoofr_over_orb = time(HOOFR) / time(ORB).
void BM_Extract_Ratio(benchmark::State& st) {
  cv::setNumThreads(1);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  auto orb = cv::ORB::create(2000, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31, 20);
  const cv::Mat img = test_image();
  double th = 0, to = 0;
  for (auto _ : st) {
    auto t0 = std::chrono::steady_clock::now();
    FeatureSet f = x.extract(img);
    auto t1 = std::chrono::steady_clock::now();
    std::vector<cv::KeyPoint> k;
    cv::Mat d;
    orb->detectAndCompute(img, cv::noArray(), k, d);
    auto t2 = std::chrono::steady_clock::now();
    th += std::chrono::duration<double, std::milli>(t1 - t0).count();
    to += std::chrono::duration<double, std::milli>(t2 - t1).count();
    benchmark::DoNotOptimize(f.descriptors.data());
  }
  st.counters["hoofr_ms"] = th / double(st.iterations());
  st.counters["orb_ms"] = to / double(st.iterations());
  st.counters["hoofr_over_orb"] = th / to;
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
}  // namespace

BENCHMARK_MAIN();
