// HOOFR-SLAM's OpenCL kernels against the scalar code on the same inputs, and all 32 mappings of
// the graph's five opencl-capable blocks over {cpu, opencl} on a short rendered stereo loop that
// Map processing corrects: same trajectory, keyframes and loops, and transfers of the declared
// edge sizes. Runs on whatever OpenCL
// runtime the machine has (POCL on CI); skips only when there is no OpenCL device.
#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/matching.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/pose_graph.hpp"
#include "algorithms/hoofr/records.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "algorithms/hoofr/vocabulary.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/data/synth/render.hpp"
#include "harness/exec/session.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#endif

using namespace adequa;
using namespace adequa::hoofr;
namespace fs = std::filesystem;

#ifdef ADEQUA_HAVE_OPENCL
namespace {

// One opencl unit and its program for the kernel tests (built once for the binary).
struct Device {
  std::vector<std::unique_ptr<Unit>> units;
  adequa::ocl::OpenClUnit* unit = nullptr;
  std::unique_ptr<hoofr::ocl::Kernels> kernels;
};
Device* device() {
  static std::once_flag once;
  static Device d;
  std::call_once(once, [] {
    if (adequa::ocl::list_devices().empty()) return;
    d.units = UnitRegistry::instance().make_units(Platform::local_default(true));
    for (auto& u : d.units)
      if (u->kind() == "opencl") d.unit = dynamic_cast<adequa::ocl::OpenClUnit*>(u.get());
    d.kernels = std::make_unique<hoofr::ocl::Kernels>(*d.unit);
  });
  return d.unit ? &d : nullptr;
}
#define REQUIRE_OPENCL()                                            \
  Device* dev = device();                                           \
  if (!dev) GTEST_SKIP() << "no OpenCL device on this machine";     \
  hoofr::ocl::Kernels& K = *dev->kernels;         \
  (void)K

cv::Mat texture(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(110));
  std::uniform_int_distribution<int> X(0, w - 1), Y(0, h - 1), R(2, 22), G(0, 255);
  for (int i = 0; i < w * h / 250; ++i) {
    if (i % 2)
      cv::circle(img, {X(rng), Y(rng)}, R(rng), cv::Scalar(G(rng)), cv::FILLED, cv::LINE_AA);
    else
      cv::rectangle(img, cv::Rect(X(rng), Y(rng), R(rng) * 2, R(rng)), cv::Scalar(G(rng)), cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

// Rendered stereo frames held in memory, a KITTI-layout dataset to the algorithm.
class MemoryStereo : public Dataset {
 public:
  explicit MemoryStereo(std::string path) : path_(std::move(path)) {}
  std::string kind() const override { return "kitti"; }
  std::string path() const override { return path_; }
  std::size_t size() const override { return frames_.size(); }
  Frame frame(std::size_t i) const override { return frames_.at(i); }
  std::optional<StereoCalibration> calibration() const override { return calib_; }

 protected:
  std::vector<Frame> frames_;
  StereoCalibration calib_;

 private:
  std::string path_;
};

// A rendered street (harness/data/synth) seen by a KITTI-like stereo rig driving 0.8 m a frame.
class RenderedStereo final : public MemoryStereo {
 public:
  RenderedStereo(int frames, int w, int h) : MemoryStereo("rendered-stereo") {
    synthworld::WorldParams wp;
    wp.seed = 3;
    const synthworld::World world(wp);
    synthworld::PinholeCamera cam;
    cam.cx = cam.cx * w / 1241.0;
    cam.cy = cam.cy * h / 376.0;
    cam.width = w;
    cam.height = h;
    calib_.fx = calib_.fy = cam.fx;
    calib_.cx = cam.cx;
    calib_.cy = cam.cy;
    calib_.baseline = 0.537;
    for (int i = 0; i < frames; ++i) {
      const synthworld::PlanarPose v = world.route().pose(world.start_s() + 0.8 * i);
      auto [cl, cr] = synthworld::stereo_cameras(v, 0.537, 1.65);
      synthworld::RenderOptions ro;
      ro.noise_seed = std::uint64_t(2 * i + 1);
      Frame f;
      f.index = i;
      f.timestamp = 0.1 * i;
      f.left = synthworld::render(world, cam, cl, ro);
      ro.noise_seed = std::uint64_t(2 * i + 2);
      f.right = synthworld::render(world, cam, cr, ro);
      frames_.push_back(f);
    }
  }
};

const RenderedStereo& rendered() {
  static const RenderedStereo d(8, 640, 240);
  return d;
}

std::vector<cv::Mat> test_images() {
  std::vector<cv::Mat> v{texture(640, 360, 1), texture(777, 301, 2), rendered().frame(0).left};
  const fs::path kitti = fs::path(ADEQUA_SHARED_DATA) / "kitti00-sample/image_0/000000.png";
  if (fs::exists(kitti)) v.push_back(cv::imread(kitti.string(), cv::IMREAD_GRAYSCALE));
  return v;
}

void expect_same_features(const FeatureSet& a, const FeatureSet& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  int bad = 0;
  for (std::size_t i = 0; i < a.size() && bad < 5; ++i) {
    const Keypoint &p = a.keypoints[i], &q = b.keypoints[i];
    const bool same = p.x == q.x && p.y == q.y && p.response == q.response && p.octave == q.octave && p.angle_bin == q.angle_bin &&
                      a.descriptors[i].bits == b.descriptors[i].bits;
    if (!same) {
      ++bad;
      ADD_FAILURE() << what << " keypoint " << i << ": cpu (" << p.x << ", " << p.y << ", R " << p.response << ", o " << int(p.octave)
                    << ", bin " << int(p.angle_bin) << ") device (" << q.x << ", " << q.y << ", R " << q.response << ", o "
                    << int(q.octave) << ", bin " << int(q.angle_bin) << "), descriptors " << hamming(a.descriptors[i], b.descriptors[i])
                    << " bits apart";
    }
  }
}

}  // namespace

TEST(HoofrOpenCl, PyramidIsBitIdenticalToCvResize) {
  REQUIRE_OPENCL();
  const HoofrExtractor cpu(ExtractorOptions{}, default_pairs());
  hoofr::ocl::OclExtractor gpu(K, ExtractorOptions{}, default_pairs());
  for (const cv::Mat& img : test_images()) {
    const auto a = cpu.build_pyramid(img), b = gpu.pyramid(img);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t l = 0; l < a.size(); ++l) {
      ASSERT_EQ(a[l].size(), b[l].size()) << "level " << l;
      EXPECT_EQ(cv::norm(a[l], b[l], cv::NORM_INF), 0.0) << img.cols << "x" << img.rows << " level " << l;
    }
  }
}

TEST(HoofrOpenCl, ExtractorGivesTheCpuKeypointsAndDescriptors) {
  REQUIRE_OPENCL();
  // FAST, non-maximum suppression, the Hessian score (float, same operation order, no
  // contraction), orientation (integer sums, atan2 in double) and the descriptor: bit-identical.
  std::vector<ExtractorOptions> variants(3);
  variants[1].bucketing = true;
  variants[2].score = ScoreType::fast;
  variants[2].nfeatures = 500;
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const HoofrExtractor cpu(variants[v], default_pairs());
    hoofr::ocl::OclExtractor gpu(K, variants[v], default_pairs());
    // Every image with the defaults; one image for the bucketing and FAST-score variants.
    const auto images = test_images();
    for (std::size_t i = 0; i < (v == 0 ? images.size() : 1); ++i) {
      const cv::Mat& img = images[i];
      const FeatureSet a = cpu.extract(img), b = gpu.extract(img);
      K.collect();
      EXPECT_GT(a.size(), 100u);
      expect_same_features(a, b, "variant " + std::to_string(v) + " " + std::to_string(img.cols) + "x" + std::to_string(img.rows));
    }
  }
}

TEST(HoofrOpenCl, StereoMatchingGivesTheCpuMatches) {
  REQUIRE_OPENCL();
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  hoofr::ocl::OclMatcher m(K);
  for (int f : {0, 5}) {
    const Frame fr = rendered().frame(std::size_t(f));
    const FeatureSet l = x.extract(fr.left), r = x.extract(fr.right);
    for (bool sub : {true, false}) {
      StereoOptions o;
      o.subpixel = sub;
      const auto cpu = match_stereo(l, r, fr.left, fr.right, 718.856, o);
      auto upload = [&](const std::vector<std::byte>& bytes, hoofr::ocl::DevBuf& b) {
        b.ensure(K.context(), bytes.size());
        K.write(b.get(), 0, bytes.size(), bytes.data());
      };
      std::vector<std::byte> lb(feature_bytes(l.size())), rb(feature_bytes(r.size()));
      pack_features(l, lb);
      pack_features(r, rb);
      hoofr::ocl::DevBuf dl, dr, il, ir;
      upload(lb, dl);
      upload(rb, dr);
      upload(pack_image(f, 0, fr.left), il);
      upload(pack_image(f, 0, fr.right), ir);
      const auto gpu = m.stereo(dl.get(), int(l.size()), dr.get(), int(r.size()), il.get(), sizeof(ImageHeader), ir.get(),
                                sizeof(ImageHeader), fr.left.cols, fr.left.rows, 718.856, o);
      K.collect();
      ASSERT_EQ(cpu.size(), gpu.size()) << "frame " << f;
      EXPECT_GT(cpu.size(), 50u);
      for (std::size_t i = 0; i < cpu.size(); ++i) {
        EXPECT_EQ(cpu[i].left, gpu[i].left);
        EXPECT_EQ(cpu[i].right, gpu[i].right);
        EXPECT_EQ(cpu[i].distance, gpu[i].distance);
        EXPECT_EQ(cpu[i].disparity, gpu[i].disparity) << "match " << i << (sub ? " (sub-pixel)" : "");
      }
    }
  }
}

TEST(HoofrOpenCl, BruteForceAndGridMatchingGiveTheCpuMatches) {
  REQUIRE_OPENCL();
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const FeatureSet a = x.extract(rendered().frame(2).left), b = x.extract(rendered().frame(3).left);
  hoofr::ocl::OclMatcher m(K);
  for (const MatchOptions o : {MatchOptions{}, MatchOptions{256, 1.0}}) {
    const auto cpu = match_bruteforce(a.descriptors, b.descriptors, o);
    const auto gpu = m.bruteforce(a.descriptors, b.descriptors, o);
    ASSERT_EQ(cpu.size(), gpu.size());
    EXPECT_GT(cpu.size(), 50u);
    for (std::size_t i = 0; i < cpu.size(); ++i) {
      EXPECT_EQ(cpu[i].query, gpu[i].query);
      EXPECT_EQ(cpu[i].train, gpu[i].train);
      EXPECT_EQ(cpu[i].distance, gpu[i].distance);
      EXPECT_EQ(cpu[i].second, gpu[i].second);
    }
    // Expected positions: each query's own position plus a shift, some outside the image.
    std::vector<cv::Point2f> pos;
    for (std::size_t i = 0; i < a.size(); ++i) pos.emplace_back(a.keypoints[i].x + float(i % 7) - 3.f, a.keypoints[i].y + (i % 50 == 0 ? -900.f : 1.5f));
    for (int cell : {40, 17}) {
      const FeatureGrid grid(b.keypoints, b.width, b.height, cell);
      const auto cg = match_grid(a.descriptors, pos, b, grid, o);
      const auto gg = m.grid(a.descriptors, pos, b, cell, o);
      K.collect();
      ASSERT_EQ(cg.size(), gg.size()) << "cell " << cell;
      EXPECT_GT(cg.size(), 50u);
      for (std::size_t i = 0; i < cg.size(); ++i) {
        EXPECT_EQ(cg[i].query, gg[i].query);
        EXPECT_EQ(cg[i].train, gg[i].train);
        EXPECT_EQ(cg[i].distance, gg[i].distance);
        EXPECT_EQ(cg[i].second, gg[i].second);
      }
    }
  }
}

TEST(HoofrOpenCl, VocabularyWordsAndScoresMatchTheCpu) {
  REQUIRE_OPENCL();
  const Vocabulary voc = Vocabulary::load(default_vocabulary_path());
  hoofr::ocl::OclVocabulary gv(K, voc, default_vocabulary_path());
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const FeatureSet a = x.extract(rendered().frame(1).left), b = x.extract(rendered().frame(6).left);
  const auto words = gv.words(a.descriptors);
  ASSERT_EQ(words.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(words[i], voc.word(a.descriptors[i])) << "descriptor " << i;
  const BowVector ca = voc.transform(a.descriptors), ga = gv.transform(a.descriptors);
  const BowVector cb = voc.transform(b.descriptors), gb = gv.transform(b.descriptors);
  K.collect();
  EXPECT_EQ(ca, ga);
  EXPECT_EQ(cb, gb);
  EXPECT_EQ(bow_score(ca, cb), bow_score(ga, gb));
}

namespace {
struct XferLog final : Observer {
  std::mutex mu;
  std::vector<TransferEvent> xfers;
  // What a block event says, copied while the run's units still exist (they are gone when
  // run_session returns, and BlockEvent points at them).
  struct Block {
    std::string block, unit_kind;
    std::int64_t device_ns;
  };
  std::vector<Block> blocks;
  void on_transfer_end(const TransferEvent& e) override {
    std::lock_guard lk(mu);
    xfers.push_back(e);
  }
  void on_block_end(const BlockEvent& e) override {
    std::lock_guard lk(mu);
    blocks.push_back({e.block->id, e.unit->kind(), e.device_ns});
  }
};
}  // namespace

// ---- Map processing's device part (OclPoseGraph) against the cpu functions.
namespace {
// A drifting square loop of n keyframes (as tests/hoofr's pose-graph test) whose poses also turn
// by large angles about every axis, so that both branches of the rotation -> quaternion
// conversion (trace > 0 and <= 0) run; odometry with a rotation bias, one loop edge.
struct LoopGraph {
  std::vector<Eigen::Isometry3d> truth, est;
  std::vector<PoseGraphEdge> edges;
};
LoopGraph loop_graph(int n) {
  LoopGraph g;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1, 1);
  for (int i = 0; i < n; ++i) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    const double a = 2 * M_PI * i / n;
    p.translation() = Eigen::Vector3d(20 * std::cos(a), 0.5 * std::sin(3 * a), 20 * std::sin(a));
    p.linear() = (Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(i % 5 == 0 ? 2.6 : 0.1 * U(rng), Eigen::Vector3d(U(rng), U(rng), U(rng)).normalized()))
                     .toRotationMatrix();
    g.truth.push_back(p);
  }
  const Eigen::Isometry3d bias(Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitY()));
  g.est.push_back(g.truth[0]);
  for (int i = 1; i < n; ++i) {
    const Eigen::Isometry3d z = g.truth[std::size_t(i - 1)].inverse() * g.truth[std::size_t(i)];
    g.edges.push_back({i - 1, i, z, 1.0, false});
    g.est.push_back(g.est.back() * z * bias);
  }
  g.edges.push_back({0, n - 1, g.truth[0].inverse() * g.truth[std::size_t(n - 1)], 1.0, true});
  return g;
}
}  // namespace

TEST(HoofrOpenCl, PoseGraphCorrectionIsBitIdenticalToTheCpu) {
  REQUIRE_OPENCL();
  if (!K.fp64()) GTEST_SKIP() << "device without cl_khr_fp64";
  for (int n : {3, 40, 130}) {  // 130: the resident records grow past their first capacity (64)
    const LoopGraph g = loop_graph(n);
    std::vector<Eigen::Isometry3d> cpu = g.est;
    const PoseGraphSummary cs = optimise_pose_graph(cpu, g.edges);
    hoofr::ocl::OclPoseGraph pg(K);
    // Out of order, as keyframes never arrive, to exercise the identity fill and overwrite.
    pg.set_vertex(n - 1, g.est.back());
    for (int i = 0; i < n; ++i) pg.set_vertex(i, g.est[std::size_t(i)]);
    for (const auto& e : g.edges) pg.add_edge(e);
    const PoseGraphSummary ds = pg.optimise(PoseGraphOptions{});
    const auto rec = pg.read_records();
    K.collect();
    ASSERT_EQ(rec.size(), std::size_t(n));
    EXPECT_GT(cs.initial_cost, 10 * cs.final_cost) << "the loop error must be corrected for the comparison to mean something";
    EXPECT_EQ(cs.iterations, ds.iterations) << "n " << n;
    EXPECT_EQ(cs.final_cost, ds.final_cost) << "n " << n;
    int diff = 0;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(rec[std::size_t(i)].id, i);
      double a[12];
      pose_to_array(cpu[std::size_t(i)], a);
      for (int c = 0; c < 12; ++c) diff += a[c] != rec[std::size_t(i)].pose[c];
    }
    EXPECT_EQ(diff, 0) << "n " << n << ": pose entries that differ from optimise_pose_graph's in any bit";
  }
}

TEST(HoofrOpenCl, PoseGraphResidualsOnTheDeviceMatchCeres) {
  REQUIRE_OPENCL();
  if (!K.fp64()) GTEST_SKIP() << "device without cl_khr_fp64";
  const LoopGraph g = loop_graph(40);
  hoofr::ocl::OclPoseGraph pg(K);
  for (int i = 0; i < 40; ++i) pg.set_vertex(i, g.est[std::size_t(i)]);
  for (const auto& e : g.edges) pg.add_edge(e);
  // A Huber scale below the loop residual, so that the robust branch is taken before the solve.
  PoseGraphOptions o;
  o.huber = 0.05;
  std::vector<double> r;
  const double before = pg.residuals(o, &r);
  ASSERT_EQ(r.size(), g.edges.size() * 8);
  for (std::size_t e = 0; e < g.edges.size(); ++e) {
    const auto& E = g.edges[e];
    const auto cpu = edge_residual(g.est[std::size_t(E.i)], g.est[std::size_t(E.j)], E.z);
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(r[8 * e + std::size_t(c)], cpu[c], 1e-12) << "edge " << e << " component " << c;
  }
  std::vector<Eigen::Isometry3d> cpu = g.est;
  const PoseGraphSummary cs = optimise_pose_graph(cpu, g.edges, o);
  const PoseGraphSummary ds = pg.optimise(o);
  const double after = pg.residuals(o);
  K.collect();
  // Tolerance 1e-10 relative: the device sums the edges in their order, Ceres in its own.
  EXPECT_NEAR(before, cs.initial_cost, 1e-10 * cs.initial_cost);
  EXPECT_NEAR(after, ds.final_cost, 1e-10 * ds.initial_cost + 1e-15);
  EXPECT_LT(after, before / 10);
}

namespace {
// Two laps of a rendered city block (harness/data/synth) seen by the KITTI stereo rig at half
// resolution (620x188, same field of view), of which the first lap and the start of the second are kept: long enough that the
// second lap is recognised and Map processing corrects the map twice, short enough to
// be run under all 32 mappings on POCL in CI. Rendered once, in memory.
class RenderedLoop final : public MemoryStereo {
 public:
  static constexpr int kLap = 70;   // frames a lap (2.1 m a frame at 10 Hz)
  // The first lap and 22 frames of the second: two loop closures (frames 72 and 84), so that the
  // second optimisation starts from the poses the first one corrected on each unit, and frames
  // tracked after each correction reached Mapping.
  static constexpr int kKept = 92;
  RenderedLoop() : MemoryStereo("rendered-loop") {
    synthworld::SynthOptions so;
    so.kind = synthworld::RigKind::Stereo;
    so.frames = 2 * kLap;
    so.laps = 2;
    so.seed = 2;
    so.lighting = "none";
    so.width = 620;
    so.height = 188;
    const synthworld::World world(synthworld::world_params_for(so));
    const synthworld::Drive drive = synthworld::plan_drive(world, so);
    // KITTI's camera at half resolution: same field of view, half the focal length.
    synthworld::PinholeCamera cam;
    cam.fx = cam.fx / 2;
    cam.fy = cam.fy / 2;
    cam.cx = cam.cx * so.width / 1241.0;
    cam.cy = cam.cy * so.height / 376.0;
    cam.width = so.width;
    cam.height = so.height;
    calib_.fx = cam.fx;
    calib_.fy = cam.fy;
    calib_.cx = cam.cx;
    calib_.cy = cam.cy;
    calib_.baseline = 0.537;
    frames_.resize(kKept);
    cv::parallel_for_(cv::Range(0, kKept), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        auto [cl, cr] = synthworld::stereo_cameras(drive.poses[std::size_t(i)], 0.537, 1.65);
        synthworld::RenderOptions ro;
        Frame& f = frames_[std::size_t(i)];
        f.index = i;
        f.timestamp = drive.times[std::size_t(i)];
        ro.noise_seed = std::uint64_t(2 * i + 11);
        f.left = synthworld::render(world, cam, cl, ro);
        ro.noise_seed = std::uint64_t(2 * i + 12);
        f.right = synthworld::render(world, cam, cr, ro);
      }
    });
  }
};

const RenderedLoop& rendered_loop() {
  static const RenderedLoop d;
  return d;
}

HoofrOptions loop_options() {
  HoofrOptions o;
  o.extraction.nfeatures = 500;
  o.tracking.keyframe_interval = 4;  // keyframes often enough for the 3-keyframe consistency rule
  o.loop.exclude_seconds = 4;        // a lap takes 7 s
  return o;
}

const std::vector<std::string>& accel_blocks() {
  static const std::vector<std::string> v = {"extract_left", "extract_right", "mapping", "loop_detection", "map_processing"};
  return v;
}

struct MappingRun {
  std::vector<Eigen::Isometry3d> trajectory;
  std::vector<FramePose> frames;
  std::vector<LoopCandidate> loops;
  std::map<int, Eigen::Isometry3d> keyframes;
  std::map<int, std::int64_t> keyframe_frame;
};

// Runs the loop sequence under mapping `mask` (bit b: accel_blocks()[b] on ocl0) and checks its
// transfers against the graph's declared edge sizes.
MappingRun run_mapping(HoofrSlam& algo, int mask) {
  const Graph& g = algo.graph();
  const Platform p = Platform::local_default(true);
  Mapping m;
  for (const auto& b : g.blocks) m.assignment[b.id] = "cpu0";
  for (std::size_t b = 0; b < accel_blocks().size(); ++b)
    if (mask & (1 << b)) m.assignment[accel_blocks()[b]] = "ocl0";
  XferLog log;
  SessionOptions o;
  o.exec.frames = std::int64_t(rendered_loop().size());
  o.exec.progress = false;
  // Sync and async alternate so that each block meets both models on both units.
  o.exec.model = std::popcount(unsigned(mask)) % 2 ? "async" : "sync";
  o.out = fs::temp_directory_path() / ("adequa_hoofr_ocl_loop_" + std::to_string(::getpid()) + "_" + std::to_string(mask));
  o.extra = {&log};
  o.trace = false;
  const auto t0 = std::chrono::steady_clock::now();
  const json s = run_session(algo, p, m, o);
  std::cout << "mapping " << mask << " (" << o.exec.model << "): " << algo.log().loops.size() << " loops, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
  MappingRun r{algo.trajectory(), algo.log().frames, algo.log().loops, algo.log().keyframes, algo.log().keyframe_frame};
  const std::string tag = "mask " + std::to_string(mask) + " (" + o.exec.model + ")";
  // Transfers: each crosses memory spaces in the direction of the mapping. Fixed-size records
  // (images, feature sets padded to capacity, poses) carry exactly the edge's declared bytes.
  // Keyframe, loop and correction records exist only on the frames where the event happens (the
  // graph declares their per-frame average): 0 bytes on other frames, and on the event's frame
  // exactly its record: a keyframe record, one LoopCandidate (the loop edge's declared size), one
  // CorrectedPose per keyframe so far.
  std::map<std::int64_t, const LoopCandidate*> loop_at;
  std::map<std::string, int> delay_of;
  for (const LoopCandidate& l : r.loops) loop_at[algo.log().keyframe_frame.at(l.query)] = &l;
  std::size_t crossing = 0;
  for (const auto& e : g.edges) crossing += m.assignment.at(e.from) != m.assignment.at(e.to);
  if (crossing == 0) {
    EXPECT_TRUE(log.xfers.empty()) << tag;
  } else {
    EXPECT_FALSE(log.xfers.empty()) << tag;
  }
  std::map<std::string, int> corrections;
  for (const auto& x : log.xfers) {
    EXPECT_NE(x.from_space, x.to_space);
    EXPECT_EQ(m.assignment.at(x.edge->from) == "ocl0", x.from_space == "ocl0") << tag;
    const std::string& port = x.edge->port;
    const auto at = loop_at.find(x.frame);
    if (port == "left" || port == "right" || port == "features" || port == "pose") {
      EXPECT_EQ(x.bytes, x.edge->bytes) << tag << " " << x.label() << " frame " << x.frame;
    } else if (port == "keyframe") {
      EXPECT_EQ(x.bytes > 0, r.frames.at(std::size_t(x.frame)).new_keyframe != 0) << tag << " " << x.label() << " frame " << x.frame;
    } else if (port == "loop") {
      EXPECT_EQ(x.bytes, at == loop_at.end() ? 0u : x.edge->bytes) << tag << " " << x.label() << " frame " << x.frame;
    } else if (port == "correction") {
      // The edge to Mapping has a delay of 1: the executor copies the record on the frame it is
      // made (when the Sink, in the same space, takes it at once) or on the next (for Mapping
      // alone), so a non-empty copy belongs to the loop of its frame or of the frame before.
      if (x.bytes > 0) {
        auto at0 = loop_at.find(x.frame);
        if (at0 == loop_at.end()) at0 = loop_at.find(x.frame - 1);
        EXPECT_TRUE(at0 != loop_at.end()) << tag << " " << x.label() << " frame " << x.frame << ": a correction with no loop";
        if (at0 != loop_at.end()) {
          EXPECT_EQ(x.bytes, std::uint64_t(at0->second->query + 1) * sizeof(CorrectedPose)) << tag << " " << x.label() << " frame " << x.frame;
        }
      }
      corrections[x.label()] += x.bytes > 0;
      delay_of[x.label()] = x.edge->delay;
    } else {
      ADD_FAILURE() << "unexpected transfer " << x.label();
    }
  }
  // A delayed copy is made on a later frame: a loop on the sequence's last frames has none.
  const std::int64_t frames_run = std::int64_t(r.frames.size());
  for (const auto& [label, n] : corrections) {
    int expect = 0;
    for (const auto& [frame, loop] : loop_at) expect += frame + delay_of[label] < frames_run;
    EXPECT_EQ(n, expect) << tag << " " << label << ": one correction a loop";
  }
  int device_blocks = 0;
  for (const auto& b : log.blocks) {
    if (b.unit_kind == "opencl") {
      ++device_blocks;
      EXPECT_GE(b.device_ns, 0) << tag << " " << b.block;
    }
  }
  EXPECT_EQ(device_blocks > 0, mask != 0) << tag;
  if (mask == 31) {
    EXPECT_FALSE(s["units"]["ocl0"]["builds"].empty());
  }
  if (mask == 16) {
    // The run records on disk: records.csv (run,frame,label,from->to,start,end,bytes,) lists each
    // transfer of the correction with its bytes (map_processing alone on the device: device ->
    // host, to Mapping and to the Sink), one CorrectedPose per keyframe on a loop's frame.
    std::ifstream in(o.out / "records.csv");
    int rows = 0, nonzero = 0;
    for (std::string line; std::getline(in, line);) {
      if (line.find(",xfer:ocl0->host:map_processing.correction,") == std::string::npos) continue;
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      if (f.size() < 7) {
        ADD_FAILURE() << "short records.csv row: " << line;
        continue;
      }
      // map_processing -> Sink has no delay: this copy is made on the loop's own frame.
      const auto at = loop_at.find(std::stoll(f[1]));
      const std::uint64_t expect = at == loop_at.end() ? 0u : std::uint64_t(at->second->query + 1) * sizeof(CorrectedPose);
      EXPECT_EQ(f[6], std::to_string(expect)) << line;
      ++rows;
      nonzero += expect > 0;
    }
    // One row a frame per copy (the executor may serve both consumers, in one space, by one copy).
    const int frames = int(rendered_loop().size());
    EXPECT_GT(rows, 0);
    EXPECT_EQ(rows % frames, 0) << rows;
    EXPECT_EQ(nonzero, rows / frames * int(r.loops.size()));
  }
  fs::remove_all(o.out);
  return r;
}

// Every mask in `masks` against the all-cpu run: same loops, keyframes, tracking decisions, and
// trajectory within 1e-9 m / 1e-9 (rotation entries). The kernels are bit-exact, so the poses are
// in practice identical; the tolerance only allows for summation order (hoofr.md §3.8).
void check_mappings(const std::vector<int>& masks) {
  // No trajectory plot per run: matplotlib's start-up (about 3 s on a loaded 2-core machine)
  // would be most of each run, and the plot is not what is compared. run_plot reports the
  // skipped plot on stderr and the run goes on (harness/util/plot.hpp).
  struct NoPlots {
    std::optional<std::string> old;
    NoPlots() {
      if (const char* e = std::getenv("ADEQUA_PYTHON")) old = e;
      ::setenv("ADEQUA_PYTHON", "/bin/false", 1);
    }
    ~NoPlots() {
      if (old) {
        ::setenv("ADEQUA_PYTHON", old->c_str(), 1);
      } else {
        ::unsetenv("ADEQUA_PYTHON");
      }
    }
  } no_plots;
  auto ds = std::shared_ptr<const Dataset>(&rendered_loop(), [](const Dataset*) {});
  HoofrSlam algo(loop_options(), ds);
  for (const auto& id : accel_blocks()) EXPECT_TRUE(algo.graph().block(id).has_kind("opencl")) << id;
  const MappingRun ref = run_mapping(algo, 0);
  ASSERT_EQ(ref.trajectory.size(), rendered_loop().size());
  // 2.1 m a frame loses a few frames in the corners (relocalised a frame later): the comparison
  // then also covers the relocalisation search on each unit.
  int tracked = 0;
  for (const auto& f : ref.frames) tracked += f.state == std::uint8_t(TrackState::tracking);
  EXPECT_GE(tracked, int(rendered_loop().size()) * 4 / 5) << "the sequence must be tracked for the comparison to mean something";
  ASSERT_GE(ref.loops.size(), 2u) << "the second lap must close loops, so that Map processing runs (twice)";
  for (const LoopCandidate& l : ref.loops) EXPECT_GT(l.query - l.match, 10) << "a loop with the first lap";
  // The correction must have moved keyframes, or Map processing would be compared doing nothing.
  double moved = 0;
  for (const auto& [id, frame] : ref.keyframe_frame)
    moved = std::max(moved, (ref.keyframes.at(id).translation() - pose_from_array(ref.frames.at(std::size_t(frame)).pose).translation()).norm());
  EXPECT_GT(moved, 1e-3) << "loop correction moved no keyframe";
  for (int mask : masks) {
    if (mask == 0) continue;
    const MappingRun r = run_mapping(algo, mask);
    const std::string tag = "mask " + std::to_string(mask);
    ASSERT_EQ(r.trajectory.size(), ref.trajectory.size()) << tag;
    ASSERT_EQ(r.loops.size(), ref.loops.size()) << tag;
    for (std::size_t i = 0; i < r.loops.size(); ++i) {
      EXPECT_EQ(r.loops[i].query, ref.loops[i].query) << tag;
      EXPECT_EQ(r.loops[i].match, ref.loops[i].match) << tag;
      EXPECT_EQ(r.loops[i].inliers, ref.loops[i].inliers) << tag;
    }
    int bad = 0;
    for (std::size_t i = 0; i < r.trajectory.size() && bad < 5; ++i) {
      const bool same = (r.trajectory[i].translation() - ref.trajectory[i].translation()).norm() < 1e-9 &&
                        (r.trajectory[i].linear() - ref.trajectory[i].linear()).norm() < 1e-9 &&
                        r.frames[i].new_keyframe == ref.frames[i].new_keyframe && r.frames[i].inliers == ref.frames[i].inliers &&
                        r.frames[i].stereo_points == ref.frames[i].stereo_points;
      if (!same) {
        ++bad;
        ADD_FAILURE() << tag << " frame " << i << ": translation "
                      << (r.trajectory[i].translation() - ref.trajectory[i].translation()).norm() << " m from the cpu run, inliers "
                      << r.frames[i].inliers << " vs " << ref.frames[i].inliers;
      }
    }
    ASSERT_EQ(r.keyframes.size(), ref.keyframes.size()) << tag;
    for (const auto& [id, pose] : ref.keyframes)
      EXPECT_LT((r.keyframes.at(id).translation() - pose.translation()).norm(), 1e-9) << tag << " keyframe " << id;
  }
}
}  // namespace

TEST(HoofrOpenCl, AccelModeRunsThePaperMappingFile) {
  // One definition (issue 17): the accel mode is profiles/paper/hoofr-paper.mapping.json on this
  // platform. Table VI: Extraction on the multi-core CPU, Mapping, Loop detection and Map
  // processing on the GPU.
  REQUIRE_OPENCL();
  auto ds = std::shared_ptr<const Dataset>(&rendered(), [](const Dataset*) {});
  HoofrSlam algo(HoofrOptions{}, ds);
  const auto am = algo.accel_mapping(Platform::local_default(true));
  ASSERT_TRUE(am);
  EXPECT_EQ(am->assignment.at("source"), "cpu0");
  EXPECT_EQ(am->assignment.at("extract_left"), "pool0");
  EXPECT_EQ(am->assignment.at("extract_right"), "pool0");
  EXPECT_EQ(am->assignment.at("mapping"), "ocl0");
  EXPECT_EQ(am->assignment.at("loop_detection"), "ocl0");
  EXPECT_EQ(am->assignment.at("map_processing"), "ocl0");
  EXPECT_EQ(am->assignment.at("sink"), "cpu0");
}

TEST(HoofrOpenCl, EveryMappingOfTheFiveBlocksGivesTheSameTrajectoryAndDeclaredTransfers) {
  REQUIRE_OPENCL();
  std::vector<int> all(32);
  for (int i = 0; i < 32; ++i) all[std::size_t(i)] = i;
  check_mappings(all);
}
#else
TEST(HoofrOpenCl, NotBuilt) { GTEST_SKIP() << "built without OpenCL"; }
#endif

#ifdef ADEQUA_HAVE_OPENCL
TEST(HoofrOpenCl, PaperMappingOnTheKittiSampleMatchesTheCpu) {
  // The real sample: frame 0 is a stereo pair, frames 1-5 are monocular (no right image), so
  // this also runs the opencl Mapping block's monocular path.
  REQUIRE_OPENCL();
  const fs::path root = fs::path(ADEQUA_SHARED_DATA) / "kitti00-sample";
  if (!fs::exists(root / "image_0/000000.png")) GTEST_SKIP() << "shared KITTI sample absent";
  std::shared_ptr<const Dataset> ds = open_dataset(root.string());
  HoofrSlam algo(HoofrOptions{}, ds);
  const Platform p = Platform::local_default(true);
  std::vector<std::vector<Eigen::Isometry3d>> runs;
  for (const Mapping& m : {mode_mapping("cpu", algo.graph(), p), *algo.accel_mapping(p)}) {
    SessionOptions o;
    o.exec.frames = std::int64_t(ds->size());
    o.exec.progress = false;
    o.trace = false;
    o.out = fs::temp_directory_path() / ("adequa_hoofr_ocl_kitti_" + std::to_string(::getpid()) + "_" + std::to_string(runs.size()));
    run_session(algo, p, m, o);
    runs.push_back(algo.trajectory());
    fs::remove_all(o.out);
  }
  ASSERT_EQ(runs[0].size(), ds->size());
  ASSERT_EQ(runs[1].size(), runs[0].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i)
    EXPECT_LT((runs[0][i].translation() - runs[1][i].translation()).norm(), 1e-9) << "frame " << i;
  EXPECT_GT(runs[0].back().translation().norm(), 1.0) << "the sample's camera moves about 0.7 m a frame";
}
#endif
