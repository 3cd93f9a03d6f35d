// HOOFR-SLAM's OpenCL kernels against the scalar code on the same inputs, and every mapping of
// the graph's opencl-capable blocks over {cpu, opencl} on a short rendered stereo sequence: same
// trajectory, same keyframes, and transfers of the declared edge sizes. Runs on whatever OpenCL
// runtime the machine has (POCL on CI); skips only when there is no OpenCL device.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/matching.hpp"
#include "algorithms/hoofr/pair_table.hpp"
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

// A rendered street (harness/data/synth) seen by a KITTI-like stereo rig driving 0.8 m a frame.
class RenderedStereo final : public Dataset {
 public:
  RenderedStereo(int frames, int w, int h) {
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
  std::string kind() const override { return "kitti"; }
  std::string path() const override { return "rendered-stereo"; }
  std::size_t size() const override { return frames_.size(); }
  Frame frame(std::size_t i) const override { return frames_.at(i); }
  std::optional<StereoCalibration> calibration() const override { return calib_; }

 private:
  std::vector<Frame> frames_;
  StereoCalibration calib_;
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
  std::vector<BlockEvent> blocks;
  void on_transfer_end(const TransferEvent& e) override {
    std::lock_guard lk(mu);
    xfers.push_back(e);
  }
  void on_block_end(const BlockEvent& e) override {
    std::lock_guard lk(mu);
    blocks.push_back(e);
  }
};
}  // namespace

TEST(HoofrOpenCl, EveryMappingGivesTheSameTrajectoryAndDeclaredTransfers) {
  REQUIRE_OPENCL();
  auto ds = std::shared_ptr<const Dataset>(&rendered(), [](const Dataset*) {});
  HoofrOptions opts;
  opts.extraction.nfeatures = 1000;
  opts.tracking.keyframe_interval = 3;  // keyframes (and their transfers) within 8 frames
  HoofrSlam algo(opts, ds);
  const Graph& g = algo.graph();
  const std::vector<std::string> accel = {"extract_left", "extract_right", "mapping", "loop_detection"};
  for (const auto& id : accel) EXPECT_TRUE(g.block(id).has_kind("opencl")) << id;
  const Platform p = Platform::local_default(true);
  // The paper's mapping (--mode accel).
  const auto am = algo.accel_mapping(p);
  ASSERT_TRUE(am);
  EXPECT_EQ(am->assignment.at("mapping"), "ocl0");
  EXPECT_EQ(am->assignment.at("loop_detection"), "ocl0");
  EXPECT_EQ(am->assignment.at("extract_left"), "cpu0");
  EXPECT_EQ(am->assignment.at("map_processing"), "cpu0");
  std::vector<Eigen::Isometry3d> reference;
  std::vector<FramePose> ref_frames;
  // The 8 mappings of the paper's three accelerable blocks (Extraction with both instances,
  // Mapping, Loop detection; Map processing has no opencl implementation), then two with the
  // Extraction instances split between the units (masks 8, 9).
  for (int mask = 0; mask < 10; ++mask) {
    Mapping m;
    for (const auto& b : g.blocks) m.assignment[b.id] = "cpu0";
    const bool ext = mask < 8 && (mask & 1);
    if (ext || mask == 8) m.assignment["extract_left"] = "ocl0";
    if (ext || mask == 9) m.assignment["extract_right"] = "ocl0";
    if (mask < 8 ? (mask & 2) : mask == 9) m.assignment["mapping"] = "ocl0";
    if (mask < 8 ? (mask & 4) : mask == 8) m.assignment["loop_detection"] = "ocl0";
    XferLog log;
    SessionOptions o;
    o.exec.frames = std::int64_t(rendered().size());
    o.exec.progress = false;
    o.exec.model = mask % 3 == 1 ? "async" : "sync";
    o.out = fs::temp_directory_path() / ("adequa_hoofr_ocl_" + std::to_string(::getpid()) + "_" + std::to_string(mask));
    o.extra = {&log};
    o.trace = false;
    const json s = run_session(algo, p, m, o);
    const auto traj = algo.trajectory();
    const auto frames = algo.log().frames;
    ASSERT_EQ(traj.size(), rendered().size()) << "mask " << mask;
    if (mask == 0) {
      reference = traj;
      ref_frames = frames;
      EXPECT_GE(int(s["keyframes"]), 2) << s.dump();
      int tracked = 0;
      for (const auto& f : frames) tracked += f.state == std::uint8_t(TrackState::tracking);
      EXPECT_GE(tracked, 6) << "the rendered sequence must be tracked for the comparison to mean something";
    } else {
      // Tolerance 1e-9 m / 1e-9 (rotation entries): the kernels are bit-exact, so in practice
      // the poses are identical; the tolerance only allows for summation order (hoofr.md §3.8).
      for (std::size_t i = 0; i < traj.size(); ++i) {
        EXPECT_LT((traj[i].translation() - reference[i].translation()).norm(), 1e-9) << "mask " << mask << " frame " << i;
        EXPECT_LT((traj[i].linear() - reference[i].linear()).norm(), 1e-9) << "mask " << mask << " frame " << i;
        EXPECT_EQ(frames[i].new_keyframe, ref_frames[i].new_keyframe) << "mask " << mask << " frame " << i;
        EXPECT_EQ(frames[i].inliers, ref_frames[i].inliers) << "mask " << mask << " frame " << i;
        EXPECT_EQ(frames[i].stereo_points, ref_frames[i].stereo_points) << "mask " << mask << " frame " << i;
      }
    }
    // Transfers: each crosses memory spaces in the direction of the mapping. Fixed-size records
    // (images, feature sets padded to capacity, poses) carry exactly the edge's declared bytes;
    // keyframe, loop and correction records exist only on the frames where the event happens
    // (the graph declares their per-frame average), so they carry 0 bytes on other frames and,
    // for keyframes, exactly the record of the keyframe made that frame.
    std::size_t crossing = 0;
    for (const auto& e : g.edges) crossing += m.assignment.at(e.from) != m.assignment.at(e.to);
    if (crossing == 0) {
      EXPECT_TRUE(log.xfers.empty());
    }
    for (const auto& x : log.xfers) {
      EXPECT_NE(x.from_space, x.to_space);
      EXPECT_EQ(m.assignment.at(x.edge->from) == "ocl0", x.from_space == "ocl0");
      const std::string& port = x.edge->port;
      if (port == "left" || port == "right" || port == "features" || port == "pose") {
        EXPECT_EQ(x.bytes, x.edge->bytes) << x.label() << " frame " << x.frame;
      } else if (port == "keyframe") {
        const FramePose& f = frames.at(std::size_t(x.frame));
        EXPECT_EQ(x.bytes > 0, f.new_keyframe != 0) << x.label() << " frame " << x.frame;
      } else if (port == "loop") {
        EXPECT_TRUE(x.bytes == 0 || x.bytes == x.edge->bytes) << x.label();
      }
    }
    if (mask != 0) {
      EXPECT_FALSE(log.xfers.empty());
    }
    for (const auto& b : log.blocks) {
      if (b.unit->kind() == "opencl") {
        EXPECT_GE(b.device_ns, 0) << b.block->id;
      }
    }
    if (mask == 7) {
      EXPECT_FALSE(s["units"]["ocl0"]["builds"].empty());
      // The same in the run records on disk: records.csv lists every transfer with its bytes.
      std::ifstream in(o.out / "records.csv");
      int image_rows = 0;
      for (std::string line; std::getline(in, line);) {
        if (line.find("xfer:host->ocl0:source.left,") == std::string::npos) continue;
        ++image_rows;
        EXPECT_EQ(line.substr(line.rfind(',', line.size() - 2) + 1, line.size() - line.rfind(',', line.size() - 2) - 2),
                  std::to_string(g.edges[0].bytes))
            << line;
      }
      EXPECT_EQ(image_rows, int(rendered().size()));
    }
    fs::remove_all(o.out);
  }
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
