#include "algorithms/hoofr/slam.hpp"

#include <cmath>
#include <cstring>
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <opencv2/features2d.hpp>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "harness/model/paper_mapping.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"

namespace adequa::hoofr {

HoofrOptions HoofrOptions::from_json(const json& extra) {
  HoofrOptions o;
  JsonView v(extra, "hoofr options");
  if (!extra.is_object()) return o;
  v.allow_only({"extractor", "nfeatures", "fast_threshold", "bucketing", "pairs", "vocabulary", "frames", "min_inliers",
                "loop_min_inliers"});
  o.extractor = v.string_or("extractor", o.extractor);
  if (o.extractor != "hoofr" && o.extractor != "orb") v.at("extractor").fail("\"hoofr\" or \"orb\"");
  // Every integer within the bound it is used at (issue 23: a silent wrap of int(4294967306) is 10).
  auto int_in = [&](const char* key, int dflt, long long lo, long long hi, const char* what) {
    return v.has(key) ? int(v.at(key).get_int_in(lo, hi, what)) : dflt;
  };
  o.extraction.nfeatures = int_in("nfeatures", o.extraction.nfeatures, 10, 100000, "a feature count");
  o.extraction.fast_threshold = int_in("fast_threshold", o.extraction.fast_threshold, 1, 255, "a FAST threshold (grey levels)");
  o.extraction.bucketing = v.bool_or("bucketing", false);
  o.pairs = v.string_or("pairs", "");
  o.vocabulary = v.string_or("vocabulary", "");
  o.max_frames = v.has("frames") ? v.at("frames").get_int_in(1, 1LL << 40, "a frame count") : -1;
  o.tracking.min_inliers = int_in("min_inliers", o.tracking.min_inliers, 1, 100000, "an inlier count");
  o.loop.min_inliers = int_in("loop_min_inliers", o.loop.min_inliers, 1, 100000, "an inlier count");
  return o;
}

namespace {

class HoofrFeatureExtractor final : public FeatureExtractor {
 public:
  HoofrFeatureExtractor(const ExtractorOptions& o, const std::vector<int>& pairs) : x_(o, pairs) {}
  FeatureSet extract(const cv::Mat& image, ThreadPool* pool) const override { return x_.extract(image, pool); }
  std::string name() const override { return "hoofr"; }

 private:
  HoofrExtractor x_;
};

class OrbFeatureExtractor final : public FeatureExtractor {
 public:
  explicit OrbFeatureExtractor(const ExtractorOptions& o) : o_(o) {}
  FeatureSet extract(const cv::Mat& image, ThreadPool*) const override {
    // The same budget, pyramid and FAST threshold as HOOFR (hoofr.md §2.1); OpenCV's default
    // Harris ranking.
    auto orb = cv::ORB::create(o_.nfeatures, float(o_.scale_factor), o_.nlevels, o_.edge_threshold, 0, 2,
                               cv::ORB::HARRIS_SCORE, 31, o_.fast_threshold);
    std::vector<cv::KeyPoint> kps;
    cv::Mat desc;
    orb->detectAndCompute(image, cv::noArray(), kps, desc);
    FeatureSet f;
    f.width = image.cols;
    f.height = image.rows;
    for (std::size_t i = 0; i < kps.size(); ++i) {
      Keypoint k;
      k.x = kps[i].pt.x;
      k.y = kps[i].pt.y;
      k.response = kps[i].response;
      k.octave = std::uint8_t(std::clamp(kps[i].octave, 0, 255));
      k.angle_bin = std::uint8_t(int(std::floor(kps[i].angle * 256.0 / 360.0 + 0.5)) & 255);
      Descriptor d;
      std::memcpy(d.bits.data(), desc.ptr(int(i)), 32);
      f.keypoints.push_back(k);
      f.descriptors.push_back(d);
    }
    return f;
  }
  std::string name() const override { return "orb"; }

 private:
  ExtractorOptions o_;
};

ThreadPool* pool_of(BlockContext& ctx) { return ctx.pool(); }

// Source: reads frame f of the dataset (pinned to the CPU).
class SourceBlock final : public BlockImpl {
 public:
  SourceBlock(std::shared_ptr<const Dataset> d, std::shared_ptr<RunLog> log) : d_(std::move(d)), log_(std::move(log)) {}
  void process(BlockContext& ctx) override {
    const Frame f = d_->frame(std::size_t(ctx.frame()));
    log_->timestamps[ctx.frame()] = f.timestamp;
    if (f.ground_truth) {
      Eigen::Isometry3d g = Eigen::Isometry3d::Identity();
      g.linear() = f.ground_truth->block<3, 3>(0, 0);
      g.translation() = f.ground_truth->col(3);
      log_->ground_truth[ctx.frame()] = g;
    }
    if (f.left.empty() || f.left.type() != CV_8UC1)
      throw InputError(d_->path() + " frame " + std::to_string(ctx.frame()), "a left image that is not 8-bit grey", "image_0 grey PNGs");
    cv::Mat right = f.right;
    if (!right.empty() && (right.size() != f.left.size() || right.type() != CV_8UC1))
      throw InputError(d_->path() + " frame " + std::to_string(ctx.frame()),
                       fmt::format("a right image of {}x{} beside a left image of {}x{}", right.cols, right.rows, f.left.cols, f.left.rows),
                       "left and right images of the same size, 8-bit grey");
    const auto l = pack_image(f.index, f.timestamp, f.left);
    const auto r = pack_image(f.index, f.timestamp, right);
    ctx.write_output<std::byte>("left", l);
    ctx.write_output<std::byte>("right", r);
  }

 private:
  std::shared_ptr<const Dataset> d_;
  std::shared_ptr<RunLog> log_;
};

class ExtractionBlock final : public BlockImpl {
 public:
  // capacity: the graph's declared bytes of the features edge. The record is padded with zeros
  // to it, so that every unit's port (and every transfer) carries the declared size; the header
  // count says how many keypoints are valid.
  ExtractionBlock(std::shared_ptr<const FeatureExtractor> x, std::size_t capacity) : x_(std::move(x)), capacity_(capacity) {}
  void process(BlockContext& ctx) override {
    const cv::Mat img = view_image(ctx.input_as<std::byte>("image"));
    FeatureSet f;
    if (!img.empty()) f = x_->extract(img, pool_of(ctx));
    const std::size_t used = feature_bytes(f.size());
    Buffer& b = ctx.output("features", std::max(used, capacity_));
    pack_features(f, b.view_mut<std::byte>());
    std::memset(b.host.data() + used, 0, b.bytes - used);
  }

 private:
  std::shared_ptr<const FeatureExtractor> x_;
  std::size_t capacity_;
};

class MappingBlock final : public BlockImpl {
 public:
  MappingBlock(Camera cam, TrackerOptions o) : tracker_(cam, o) {}
  void process(BlockContext& ctx) override {
    // Corrections of Map processing arrive one frame late (fixed delay, hoofr.md §3.8).
    if (ctx.has_input("correction")) {
      const auto c = ctx.input_as<CorrectedPose>("correction");
      std::map<int, Eigen::Isometry3d> poses;
      for (const CorrectedPose& p : c) poses[p.id] = pose_from_array(p.pose);
      tracker_.apply_correction(poses);
    }
    ImageHeader h;
    const cv::Mat li = view_image(ctx.input_as<std::byte>("left_image"), &h);
    const cv::Mat ri = view_image(ctx.input_as<std::byte>("right_image"));
    const FeatureSet lf = unpack_features(ctx.input_as<std::byte>("left_features"), "left features");
    const FeatureSet rf = unpack_features(ctx.input_as<std::byte>("right_features"), "right features");
    const FrameResult r = tracker_.track(ctx.frame(), h.timestamp, lf, ri.empty() ? nullptr : &rf, li, ri, pool_of(ctx));
    const FramePose fp = frame_pose(r);
    ctx.write_output<FramePose>("pose", std::span<const FramePose>(&fp, 1));
    if (r.new_keyframe) {
      const auto kb = pack_keyframe(tracker_.keyframes().back());
      ctx.write_output<std::byte>("keyframe", kb);
    } else {
      ctx.output("keyframe", 0);
    }
  }

 private:
  Tracker tracker_;
};

class LoopBlock final : public BlockImpl {
 public:
  LoopBlock(std::shared_ptr<const Vocabulary> v, Camera cam, LoopOptions lo, TrackerOptions to)
      : voc_(std::move(v)), det_(voc_.get(), cam, lo, to) {}
  void process(BlockContext& ctx) override {
    const auto kb = ctx.input_as<std::byte>("keyframe");
    std::optional<LoopCandidate> c;
    if (!kb.empty() && voc_) c = det_.process(unpack_keyframe(kb), pool_of(ctx));
    if (c)
      ctx.write_output<LoopCandidate>("loop", std::span<const LoopCandidate>(&*c, 1));
    else
      ctx.output("loop", 0);
  }

 private:
  std::shared_ptr<const Vocabulary> voc_;
  LoopDetector det_;
};

class MapProcessingBlock final : public BlockImpl {
 public:
  explicit MapProcessingBlock(PoseGraphOptions o) : o_(o) {}
  void process(BlockContext& ctx) override {
    const auto kb = ctx.input_as<std::byte>("keyframe");
    if (!kb.empty()) {
      const KeyFrame kf = unpack_keyframe(kb);
      if (int(poses_.size()) <= kf.id) poses_.resize(std::size_t(kf.id) + 1, Eigen::Isometry3d::Identity());
      poses_[std::size_t(kf.id)] = kf.pose;
      if (kf.previous >= 0) edges_.push_back({kf.previous, kf.id, kf.odometry, 1.0, false});
    }
    const auto loops = ctx.input_as<LoopCandidate>("loop");
    if (loops.empty()) {
      ctx.output("correction", 0);
      return;
    }
    for (const LoopCandidate& l : loops) edges_.push_back({l.match, l.query, pose_from_array(l.z), 1.0, true});
    optimise_pose_graph(poses_, edges_, o_);
    std::vector<CorrectedPose> out(poses_.size());
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      out[i].id = int(i);
      pose_to_array(poses_[i], out[i].pose);
    }
    ctx.write_output<CorrectedPose>("correction", out);
  }

 private:
  PoseGraphOptions o_;
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<PoseGraphEdge> edges_;
};

class SinkBlock final : public BlockImpl {
 public:
  explicit SinkBlock(std::shared_ptr<RunLog> log) : log_(std::move(log)) {}
  void process(BlockContext& ctx) override {
    for (const FramePose& p : ctx.input_as<FramePose>("pose")) {
      log_->frames.push_back(p);
      if (p.state == std::uint8_t(TrackState::lost)) ++log_->lost;
      if (p.state == std::uint8_t(TrackState::relocalised)) ++log_->relocalised;
    }
    const auto kb = ctx.input_as<std::byte>("keyframe");
    if (!kb.empty()) {
      const KeyFrame kf = unpack_keyframe(kb);
      log_->keyframes[kf.id] = kf.pose;
      log_->keyframe_frame[kf.id] = kf.frame;
      if (kf.previous >= 0) log_->odometry_edges.emplace_back(kf.previous, kf.id);
    }
    for (const LoopCandidate& l : ctx.input_as<LoopCandidate>("loop")) log_->loops.push_back(l);
    for (const CorrectedPose& c : ctx.input_as<CorrectedPose>("correction")) log_->keyframes[c.id] = pose_from_array(c.pose);
  }

 private:
  std::shared_ptr<RunLog> log_;
};

}  // namespace

std::unique_ptr<FeatureExtractor> make_extractor(const std::string& kind, const ExtractorOptions& o, const std::vector<int>& pairs) {
  if (kind == "orb") return std::make_unique<OrbFeatureExtractor>(o);
  if (kind == "hoofr") return std::make_unique<HoofrFeatureExtractor>(o, pairs);
  throw InputError("--extractor", "\"" + kind + "\"", "hoofr or orb");
}

HoofrSlam::HoofrSlam(HoofrOptions opts, std::shared_ptr<const Dataset> dataset) : opts_(std::move(opts)), dataset_(std::move(dataset)) {
#if defined(__x86_64__) && defined(__POPCNT__)
  // This library was built with -mpopcnt (ADEQUA_POPCNT, CMakeLists.txt): refuse a CPU without it
  // here, before any Hamming distance, rather than die of SIGILL.
  if (!__builtin_cpu_supports("popcnt"))
    throw std::runtime_error("hoofr: this CPU has no POPCNT instruction; rebuild with cmake -DADEQUA_POPCNT=OFF");
#endif
  if (!dataset_) {
    // Only the graph (`graph show` without --dataset): edges sized for a KITTI image.
    build_graph(kNominalWidth * kNominalHeight);
    graph_.name = "hoofr (edges for a 1241x376 KITTI image; --dataset sizes them)";
    return;
  }
  const auto calib = dataset_->calibration();
  if (!calib || calib->fx <= 0 || calib->baseline <= 0)
    throw InputError((std::filesystem::path(dataset_->path()) / "calib.txt").string(), calib ? "a calibration without a stereo baseline" : "no calibration",
                     "P0 and P1 projection matrices of a rectified stereo pair");
  cam_ = Camera{calib->fx, calib->fy, calib->cx, calib->cy, calib->baseline};
  // P1 with its own principal point: the disparity window moves with the disparity at infinity
  // (min_disparity and max_disparity are depth limits, so they are relative to it).
  if (calib->P0(2, 2) != 0 && calib->P1(2, 2) != 0) cam_.d_inf = calib->P0(0, 2) - calib->P1(0, 2);  // both given
  if (cam_.d_inf != 0) {
    opts_.tracking.stereo.min_disparity += cam_.d_inf;
    if (opts_.tracking.stereo.max_disparity > 0) opts_.tracking.stereo.max_disparity += cam_.d_inf;
  }
  pairs_ = opts_.pairs.empty() ? default_pairs() : load_pairs(opts_.pairs);
  if (opts_.vocabulary != "none")
    vocabulary_ = std::make_shared<Vocabulary>(Vocabulary::load(opts_.vocabulary.empty() ? default_vocabulary_path() : std::filesystem::path(opts_.vocabulary)));
  log_ = std::make_shared<RunLog>();

  build_graph(std::uint64_t(dataset_->frame(0).left.total()));
}

void HoofrSlam::build_graph(std::uint64_t image_pixels) {
  // The graph of hoofr.md §3.3, with nominal bytes for N features at the dataset's image size.
  const std::uint64_t img = sizeof(ImageHeader) + image_pixels;
  const std::uint64_t feat = feature_bytes(std::size_t(opts_.extraction.nfeatures));
  const std::uint64_t kf = keyframe_bytes(std::size_t(opts_.extraction.nfeatures), std::size_t(opts_.extraction.nfeatures) / 2);
  const double kf_rate = 1.0 / opts_.tracking.keyframe_interval;
  graph_.name = "hoofr";
  graph_.add_block({.id = "source", .group = "Source", .kinds = {"cpu"}, .outputs = {{"left", "image"}, {"right", "image"}}, .io = true});
  for (const char* side : {"left", "right"})
    graph_.add_block({.id = std::string("extract_") + side,
                      .group = "Extraction",
                      .kinds = {"cpu", "cpu_pool", "opencl"},
                      .inputs = {{"image", "image"}},
                      .outputs = {{"features", "features"}},
                      .functions = {"adequa::hoofr::HoofrExtractor::build_pyramid", "adequa::hoofr::HoofrExtractor::detect",
                                    "adequa::hoofr::HoofrExtractor::describe"},
                      .splittable = true});
  graph_.add_block({.id = "mapping",
                    .group = "Mapping",
                    .kinds = {"cpu", "cpu_pool", "opencl"},
                    .inputs = {{"left_image", "image"}, {"right_image", "image"}, {"left_features", "features"},
                               {"right_features", "features"}, {"correction", "poses"}},
                    .outputs = {{"pose", "frame_pose"}, {"keyframe", "keyframe"}},
                    .functions = {"adequa::hoofr::match_stereo", "adequa::hoofr::match_grid", "adequa::hoofr::pnp_ransac"}});
  graph_.add_block({.id = "loop_detection",
                    .group = "Loop detection",
                    .kinds = {"cpu", "cpu_pool", "opencl"},
                    .inputs = {{"keyframe", "keyframe"}},
                    .outputs = {{"loop", "loop"}},
                    .functions = {"adequa::hoofr::Vocabulary::transform", "adequa::hoofr::LoopDetector::verify"},
                    .activation = kf_rate});
  graph_.add_block({.id = "map_processing",
                    .group = "Map processing",
                    // opencl: keyframe poses resident on the device, converted to and from
                    // Ceres's parameters there; the Ceres solve itself stays on the host.
                    .kinds = {"cpu", "opencl"},
                    .inputs = {{"keyframe", "keyframe"}, {"loop", "loop"}},
                    .outputs = {{"correction", "poses"}},
                    .functions = {"adequa::hoofr::optimise_pose_graph", "adequa::hoofr::solve_pose_graph"},
                    .activation = kf_rate});
  graph_.add_block({.id = "sink",
                    .group = "Sink",
                    .kinds = {"cpu"},
                    .inputs = {{"pose", "frame_pose"}, {"keyframe", "keyframe"}, {"loop", "loop"}, {"correction", "poses"}},
                    .io = true});
  graph_.connect("source", "left", "extract_left", "image", img);
  graph_.connect("source", "right", "extract_right", "image", img);
  graph_.connect("source", "left", "mapping", "left_image", img);
  graph_.connect("source", "right", "mapping", "right_image", img);
  graph_.connect("extract_left", "features", "mapping", "left_features", feat);
  graph_.connect("extract_right", "features", "mapping", "right_features", feat);
  graph_.connect("mapping", "keyframe", "loop_detection", "keyframe", std::uint64_t(double(kf) * kf_rate));
  graph_.connect("mapping", "keyframe", "map_processing", "keyframe", std::uint64_t(double(kf) * kf_rate));
  graph_.connect("loop_detection", "loop", "map_processing", "loop", sizeof(LoopCandidate));
  graph_.connect("map_processing", "correction", "mapping", "correction", 100 * sizeof(CorrectedPose), 1);
  graph_.connect("mapping", "pose", "sink", "pose", sizeof(FramePose));
  graph_.connect("mapping", "keyframe", "sink", "keyframe", std::uint64_t(double(kf) * kf_rate));
  graph_.connect("loop_detection", "loop", "sink", "loop", sizeof(LoopCandidate));
  graph_.connect("map_processing", "correction", "sink", "correction", 100 * sizeof(CorrectedPose));
  graph_.validate("hoofr graph");
}

std::int64_t HoofrSlam::frames_available() const {
  if (!dataset_) return 0;
  const auto n = std::int64_t(dataset_->size());
  return opts_.max_frames >= 0 ? std::min(n, opts_.max_frames) : n;
}

void HoofrSlam::begin_run(int) { *log_ = RunLog{}; }

std::unique_ptr<BlockImpl> HoofrSlam::make_block(const BlockSpec& b, Unit& unit) {
  if (unit.kind() == "opencl") {
#ifdef ADEQUA_HAVE_OPENCL
    // Extraction, Mapping, Loop detection and Map processing (algorithms/hoofr/opencl/); Source
    // and Sink have none.
    ocl::OclConfig c{&opts_, cam_, pairs_, vocabulary_,
                     opts_.vocabulary.empty() ? default_vocabulary_path() : std::filesystem::path(opts_.vocabulary)};
    if (auto impl = ocl::make_block(b, c)) return impl;
#endif
    throw InputError("mapping", "hoofr block " + b.id + " on opencl unit " + unit.id(), "a block with an opencl implementation");
  }
  if (b.id == "source") return std::make_unique<SourceBlock>(dataset_, log_);
  if (b.id == "extract_left" || b.id == "extract_right")
    return std::make_unique<ExtractionBlock>(std::shared_ptr<const FeatureExtractor>(make_extractor(opts_.extractor, opts_.extraction, pairs_)),
                                             feature_bytes(std::size_t(opts_.extraction.nfeatures)));
  if (b.id == "mapping") return std::make_unique<MappingBlock>(cam_, opts_.tracking);
  if (b.id == "loop_detection") return std::make_unique<LoopBlock>(vocabulary_, cam_, opts_.loop, opts_.tracking);
  if (b.id == "map_processing") return std::make_unique<MapProcessingBlock>(opts_.pose_graph);
  if (b.id == "sink") return std::make_unique<SinkBlock>(log_);
  throw std::logic_error("hoofr has no block " + b.id);
}

std::optional<Mapping> HoofrSlam::accel_mapping(const Platform& p) const {
  // The paper's CPU-GPU version (Table VI) is data, defined once: profiles/paper/hoofr-paper.mapping.json.
  return paper_accel_mapping("hoofr", graph_, p);
}

std::vector<Eigen::Isometry3d> HoofrSlam::trajectory() const {
  std::vector<Eigen::Isometry3d> out;
  for (const FramePose& p : log_->frames) {
    auto it = log_->keyframes.find(p.reference);
    out.push_back(it == log_->keyframes.end() ? pose_from_array(p.pose) : it->second * pose_from_array(p.relative));
  }
  return out;
}

namespace {
std::string kitti_line(const Eigen::Isometry3d& p) {
  std::string s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) s += fmt::format("{}{:.9e}", (r || c) ? " " : "", c < 3 ? p.linear()(r, c) : p.translation()(r));
  return s + "\n";
}
}  // namespace

void HoofrSlam::end_run(int, const std::filesystem::path& out, bool) {
  ensure_writable_dir(out);
  const auto traj = trajectory();
  std::string kitti, tum = "# timestamp tx ty tz qx qy qz qw (camera-to-world, HOOFR-SLAM)\n";
  for (std::size_t i = 0; i < traj.size(); ++i) {
    kitti += kitti_line(traj[i]);
    const Eigen::Quaterniond q(traj[i].linear());
    const double ts = log_->timestamps.count(log_->frames[i].frame) ? log_->timestamps.at(log_->frames[i].frame) : 0.0;
    const Eigen::Vector3d t = traj[i].translation();
    tum += fmt::format("{:.6f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n", ts, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
  }
  write_file_atomic(out / "trajectory.txt", kitti);
  write_file_atomic(out / "trajectory.tum", tum);
  json kg = {{"format", "adequa.hoofr_keyframes/1"}, {"keyframes", json::array()}, {"odometry_edges", json::array()}, {"loop_edges", json::array()}};
  for (const auto& [id, p] : log_->keyframes) {
    std::vector<double> m(12);
    pose_to_array(p, m.data());
    kg["keyframes"].push_back({{"id", id}, {"frame", log_->keyframe_frame[id]}, {"pose", m}});
  }
  for (const auto& [a, b] : log_->odometry_edges) kg["odometry_edges"].push_back({a, b});
  for (const LoopCandidate& l : log_->loops) kg["loop_edges"].push_back({{"match", l.match}, {"query", l.query}, {"inliers", l.inliers}});
  write_file_atomic(out / "keyframes.json", dump_pretty(kg));
  // Top-view plot (never fails the run when matplotlib is missing).
  json pd = {{"title", "HOOFR-SLAM (" + opts_.extractor + ")"}, {"estimate", json::array()}, {"ground_truth", json::array()},
             {"keyframes", json::array()}, {"loops", json::array()}};
  std::optional<Eigen::Isometry3d> g0;
  for (std::size_t i = 0; i < traj.size(); ++i) {
    pd["estimate"].push_back({traj[i].translation().x(), traj[i].translation().z()});
    auto it = log_->ground_truth.find(log_->frames[i].frame);
    if (it == log_->ground_truth.end()) continue;
    if (!g0) g0 = it->second.inverse();
    const Eigen::Vector3d g = (*g0 * it->second).translation();
    pd["ground_truth"].push_back({g.x(), g.z()});
  }
  for (const auto& [id, p] : log_->keyframes) pd["keyframes"].push_back({p.translation().x(), p.translation().z()});
  for (const LoopCandidate& l : log_->loops) {
    auto a = log_->keyframes.find(l.query), b = log_->keyframes.find(l.match);
    if (a != log_->keyframes.end() && b != log_->keyframes.end())
      pd["loops"].push_back({{a->second.translation().x(), a->second.translation().z()}, {b->second.translation().x(), b->second.translation().z()}});
  }
  run_plot("hoofr_trajectory", pd, out / "trajectory.png");
}

json HoofrSlam::summary() const {
  json s = {{"frames", log_->frames.size()},
            {"keyframes", log_->keyframes.size()},
            {"loop_closures", log_->loops.size()},
            {"lost_frames", log_->lost},
            {"relocalised_frames", log_->relocalised},
            {"extractor", opts_.extractor}};
  json loops = json::array();
  for (const LoopCandidate& l : log_->loops) {
    auto qf = log_->keyframe_frame.find(l.query), mf = log_->keyframe_frame.find(l.match);
    loops.push_back({{"query_keyframe", l.query},
                     {"match_keyframe", l.match},
                     {"query_frame", qf == log_->keyframe_frame.end() ? -1 : qf->second},
                     {"match_frame", mf == log_->keyframe_frame.end() ? -1 : mf->second},
                     {"inliers", l.inliers}});
  }
  s["loops"] = loops;
  if (!log_->frames.empty() && log_->ground_truth.size() >= log_->frames.size()) {
    std::vector<Eigen::Isometry3d> gt, est = trajectory();
    for (const FramePose& p : log_->frames) gt.push_back(log_->ground_truth.at(p.frame));
    // Express the ground truth relative to the first processed frame (the estimate's origin).
    const Eigen::Isometry3d g0 = gt.front().inverse();
    for (auto& g : gt) g = g0 * g;
    s["metrics"] = evaluate_trajectory(gt, est).to_json();
    // Each accepted closure scored against the ground truth: false when the two frames' true
    // positions are more than 5 m apart (issue 16's definition, as in bench/hoofr_worlds).
    int truthful = 0, wrong = 0;
    for (const json& l : loops) {
      const std::int64_t q = l["query_frame"].get<std::int64_t>(), m = l["match_frame"].get<std::int64_t>();
      auto gq = log_->ground_truth.find(q), gm = log_->ground_truth.find(m);
      if (gq == log_->ground_truth.end() || gm == log_->ground_truth.end()) continue;
      ((gq->second.translation() - gm->second.translation()).norm() > 5.0 ? wrong : truthful) += 1;
    }
    s["metrics"]["loop_closures_true"] = truthful;
    s["metrics"]["loop_closures_false"] = wrong;
  }
  return s;
}

}  // namespace adequa::hoofr
