// HOOFR-SLAM's opencl blocks. Extraction runs on the device except its two cuts (ocl_hoofr.hpp).
// Map processing keeps the keyframe poses on the device and converts them there around the
// host's Ceres solve (OclPoseGraph).
// Mapping and Loop detection are partly sequential: their data-parallel searches (stereo
// matching, grid-restricted and brute-force Hamming matching, vocabulary words) run as kernels on
// the inputs that already sit on the device; prediction, PnP-RANSAC, the keyframe decision, the
// keyframe store, the database query and the consistency rule run on the host in Tracker and
// LoopDetector themselves, which take their searches through an interface (TrackerSearches,
// LoopSearches): here those are the kernels.
#ifdef ADEQUA_HAVE_OPENCL
#include <algorithm>
#include <cstring>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#include "algorithms/hoofr/records.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/util/error.hpp"

namespace adequa::hoofr::ocl {

namespace {

adequa::ocl::OpenClUnit& ocl_unit(BlockContext& ctx) {
  auto* u = dynamic_cast<adequa::ocl::OpenClUnit*>(&ctx.unit());
  if (!u) throw std::logic_error("HOOFR opencl block " + ctx.spec().id + " on a unit of kind " + ctx.unit().kind());
  return *u;
}

// A device input read back to the host (what the sequential host part needs).
std::vector<std::byte> read_input(Kernels& k, const Buffer& b, std::size_t bytes = SIZE_MAX) {
  std::vector<std::byte> out(std::min(bytes, b.bytes));
  if (!out.empty()) k.read(adequa::ocl::mem(b), 0, out.size(), out.data());
  return out;
}

void write_output(Kernels& k, BlockContext& ctx, const char* port, const void* data, std::size_t bytes) {
  Buffer& b = ctx.output(port, bytes);
  if (bytes) k.write(adequa::ocl::mem(b), 0, bytes, data);
}

ImageHeader image_header(Kernels& k, const Buffer& b) {
  ImageHeader h;
  if (b.bytes >= sizeof h) k.read(adequa::ocl::mem(b), 0, sizeof h, &h);
  if (b.bytes < sizeof h + std::size_t(std::max(h.width, 0)) * std::size_t(std::max(h.height, 0))) h.width = h.height = 0;
  return h;
}

class ExtractionBlock final : public BlockImpl {
 public:
  ExtractionBlock(ExtractorOptions o, std::vector<int> pairs) : o_(o), pairs_(std::move(pairs)) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up(*k_, o_, pairs_);
    x_ = std::make_unique<OclExtractor>(*k_, o_, pairs_);
    k_->collect();
  }
  void process(BlockContext& ctx) override {
    const Buffer& in = ctx.input("image");
    const ImageHeader h = image_header(*k_, in);
    // Fixed-capacity record: the port always carries the graph's declared bytes (nfeatures
    // keypoints), more only if bucketing keeps more; the tail is zero.
    const std::size_t nominal = feature_bytes(std::size_t(o_.nfeatures));
    Buffer* out = nullptr;
    auto alloc = [&](std::size_t bytes) {
      out = &ctx.output("features", std::max(bytes, nominal));
      return adequa::ocl::mem(*out);
    };
    std::size_t n = 0;
    if (h.width > 0 && h.height > 0) {
      n = x_->extract(adequa::ocl::mem(in), sizeof(ImageHeader), h.width, h.height, alloc);
    } else {
      alloc(feature_bytes(0));
      const FeatureHeader fh{};
      k_->write(adequa::ocl::mem(*out), 0, sizeof fh, &fh);
    }
    k_->fill_zero(adequa::ocl::mem(*out), feature_bytes(n), out->bytes - feature_bytes(n));
    ctx.report_device_ns(k_->collect().total_device_ns);
  }

 private:
  ExtractorOptions o_;
  std::vector<int> pairs_;
  std::unique_ptr<Kernels> k_;
  std::unique_ptr<OclExtractor> x_;
};

// The Mapping block's searches on the device (stereo matching over the feature and image
// records already there, the grid and brute-force Hamming searches against the left
// descriptors at word 4 + 4 n of their record); the tracking logic is Tracker's own.
class OclSearches final : public TrackerSearches {
 public:
  struct DeviceFrame {
    cl_mem left = nullptr, right = nullptr;  // feature records
    int nl = 0, nr = 0;
    cl_mem limg = nullptr, rimg = nullptr;   // image records (header + pixels)
    int w = 0, h = 0;
  };
  OclSearches(OclMatcher& m, const Camera& cam, const TrackerOptions& o, const FeatureSet& left, const DeviceFrame& d)
      : m_(m), cam_(cam), o_(o), left_(left), d_(d) {}
  std::vector<StereoMatch> stereo() override {
    return m_.stereo(d_.left, d_.nl, d_.right, d_.nr, d_.limg, sizeof(ImageHeader), d_.rimg, sizeof(ImageHeader), d_.w, d_.h, cam_.fx, o_.stereo);
  }
  std::vector<Match> grid(const std::vector<Descriptor>& qd, const std::vector<cv::Point2f>& qp, int cell) override {
    return m_.grid(qd, qp, left_, d_.left, desc_words(), cell, o_.match);
  }
  std::vector<Match> bruteforce(const std::vector<Descriptor>& qd) override { return m_.bruteforce(qd, d_.left, desc_words(), d_.nl, o_.match); }

 private:
  std::size_t desc_words() const { return 4 + 4 * std::size_t(d_.nl); }
  OclMatcher& m_;
  const Camera& cam_;
  const TrackerOptions& o_;
  const FeatureSet& left_;
  const DeviceFrame& d_;
};

class MappingBlock final : public BlockImpl {
 public:
  MappingBlock(Camera cam, TrackerOptions o, ExtractorOptions eo, std::vector<int> pairs) : cam_(cam), o_(o), eo_(eo), pairs_(std::move(pairs)) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up(*k_, eo_, pairs_);
    m_ = std::make_unique<OclMatcher>(*k_);
    t_ = std::make_unique<Tracker>(cam_, o_);
  }
  void process(BlockContext& ctx) override {
    if (ctx.has_input("correction")) {
      const auto bytes = read_input(*k_, ctx.input("correction"));
      std::vector<CorrectedPose> c(bytes.size() / sizeof(CorrectedPose));
      if (!c.empty()) std::memcpy(c.data(), bytes.data(), c.size() * sizeof(CorrectedPose));
      std::map<int, Eigen::Isometry3d> poses;
      for (const CorrectedPose& p : c) poses[p.id] = pose_from_array(p.pose);
      t_->apply_correction(poses);
    }
    const Buffer& lib = ctx.input("left_image");
    const Buffer& rib = ctx.input("right_image");
    const ImageHeader lh = image_header(*k_, lib), rh = image_header(*k_, rib);
    const Buffer& lfb = ctx.input("left_features");
    const Buffer& rfb = ctx.input("right_features");
    // The host part needs the left keypoints and descriptors (PnP, keyframes); the right ones
    // are only searched, on the device, so only their header comes back.
    FeatureHeader lfh{}, rfh{};
    if (lfb.bytes >= sizeof lfh) k_->read(adequa::ocl::mem(lfb), 0, sizeof lfh, &lfh);
    if (rfb.bytes >= sizeof rfh) k_->read(adequa::ocl::mem(rfb), 0, sizeof rfh, &rfh);
    const FeatureSet lf = unpack_features(read_input(*k_, lfb, feature_bytes(lfh.count)), "left features");
    if (rfb.bytes < feature_bytes(rfh.count))
      throw InputError("right features", std::to_string(rfb.bytes) + " bytes for " + std::to_string(rfh.count) + " keypoints",
                       std::to_string(feature_bytes(rfh.count)) + " bytes");
    OclSearches::DeviceFrame d;
    d.left = adequa::ocl::mem(lfb);
    d.nl = int(lf.size());
    d.right = adequa::ocl::mem(rfb);
    d.nr = int(rfh.count);
    const bool have_right = rh.width > 0 && rh.height > 0;
    if (have_right && (rh.width != lh.width || rh.height != lh.height))
      throw InputError("right image", "a different size from the left", "left and right images of the same size");
    d.limg = adequa::ocl::mem(lib);
    d.rimg = have_right ? adequa::ocl::mem(rib) : nullptr;
    d.w = lh.width;
    d.h = lh.height;
    OclSearches searches(*m_, cam_, o_, lf, d);
    const FrameResult r = t_->track(ctx.frame(), lh.timestamp, lf, have_right && d.nr > 0, searches);
    const FramePose fp = frame_pose(r);
    write_output(*k_, ctx, "pose", &fp, sizeof fp);
    if (r.new_keyframe) {
      const auto kb = pack_keyframe(t_->keyframes().back());
      write_output(*k_, ctx, "keyframe", kb.data(), kb.size());
    } else {
      ctx.output("keyframe", 0);
    }
    ctx.report_device_ns(k_->collect().total_device_ns);
  }

 private:
  Camera cam_;
  TrackerOptions o_;
  ExtractorOptions eo_;
  std::vector<int> pairs_;
  std::unique_ptr<Kernels> k_;
  std::unique_ptr<OclMatcher> m_;
  std::unique_ptr<Tracker> t_;
};

// Loop detection's searches on the device: the vocabulary words and the verification's
// brute-force Hamming search; the detection logic is LoopDetector's own.
class OclLoopSearches final : public LoopSearches {
 public:
  OclLoopSearches(Kernels& k, const Vocabulary& v, const std::filesystem::path& file, const MatchOptions& o) : voc_(k, v, file), m_(k), o_(o) {}
  BowVector words(const std::vector<Descriptor>& d) override { return voc_.transform(d); }
  std::vector<Match> bruteforce(const std::vector<Descriptor>& q, const std::vector<Descriptor>& t) override { return m_.bruteforce(q, t, o_); }

 private:
  OclVocabulary voc_;
  OclMatcher m_;
  MatchOptions o_;
};

class LoopBlock final : public BlockImpl {
 public:
  explicit LoopBlock(const OclConfig& c) : c_(c), options_(*c.options) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up(*k_, options_.extraction, c_.pairs);
    if (c_.vocabulary) {
      searches_ = std::make_unique<OclLoopSearches>(*k_, *c_.vocabulary, c_.vocabulary_file, options_.tracking.match);
      det_ = std::make_unique<LoopDetector>(c_.vocabulary.get(), c_.camera, options_.loop, options_.tracking);
    }
  }
  void process(BlockContext& ctx) override {
    const auto kb = read_input(*k_, ctx.input("keyframe"));
    std::optional<LoopCandidate> c;
    if (!kb.empty() && det_) c = det_->process(unpack_keyframe(kb), *searches_);
    if (c)
      write_output(*k_, ctx, "loop", &*c, sizeof *c);
    else
      ctx.output("loop", 0);
    ctx.report_device_ns(k_->collect().total_device_ns);
  }

 private:
  OclConfig c_;
  HoofrOptions options_;
  std::unique_ptr<Kernels> k_;
  std::unique_ptr<OclLoopSearches> searches_;
  std::unique_ptr<LoopDetector> det_;
};

// Map processing on the device (hoofr.md §3.7): the pose graph's vertices (keyframe poses) stay
// on the device as the correction records; after a loop the device converts them to Ceres's
// parameters, the host runs the Ceres solve (sequential: it stays on the host, the founding paper
// kept all of Map processing on the CPU), and the device writes the corrected keyframe poses,
// copied device to device into the correction port. The result equals the cpu block's bit for
// bit (OclPoseGraph). Keyframe and loop records are read back for their headers (ids, odometry,
// loop measurement): the edges are host data for Ceres.
class MapProcessingBlock final : public BlockImpl {
 public:
  explicit MapProcessingBlock(PoseGraphOptions o) : o_(o) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up_pose_graph(*k_);
    g_ = std::make_unique<OclPoseGraph>(*k_);
    k_->collect();
  }
  void process(BlockContext& ctx) override {
    const auto kb = read_input(*k_, ctx.input("keyframe"));
    if (!kb.empty()) {
      const KeyFrame kf = unpack_keyframe(kb);
      g_->set_vertex(kf.id, kf.pose);
      if (kf.previous >= 0) g_->add_edge({kf.previous, kf.id, kf.odometry, 1.0, false});
    }
    const auto lb = read_input(*k_, ctx.input("loop"));
    std::vector<LoopCandidate> loops(lb.size() / sizeof(LoopCandidate));
    if (!loops.empty()) std::memcpy(loops.data(), lb.data(), loops.size() * sizeof(LoopCandidate));
    if (loops.empty()) {
      ctx.output("correction", 0);
    } else {
      for (const LoopCandidate& l : loops) g_->add_edge({l.match, l.query, pose_from_array(l.z), 1.0, true});
      g_->optimise(o_);
      const std::size_t bytes = std::size_t(g_->vertices()) * sizeof(CorrectedPose);
      Buffer& out = ctx.output("correction", bytes);
      adequa::ocl::check(clEnqueueCopyBuffer(k_->queue(), g_->records(), adequa::ocl::mem(out), 0, 0, bytes, 0, nullptr, nullptr),
                         "clEnqueueCopyBuffer");
    }
    ctx.report_device_ns(k_->collect().total_device_ns);
  }

 private:
  PoseGraphOptions o_;
  std::unique_ptr<Kernels> k_;
  std::unique_ptr<OclPoseGraph> g_;
};

}  // namespace

std::unique_ptr<BlockImpl> make_block(const BlockSpec& spec, const OclConfig& cfg) {
  const HoofrOptions& o = *cfg.options;
  if (spec.id == "extract_left" || spec.id == "extract_right") {
    if (o.extractor != "hoofr")
      throw InputError("extractor", "\"" + o.extractor + "\" on an opencl unit", "the hoofr extractor (the only one with OpenCL kernels)");
    return std::make_unique<ExtractionBlock>(o.extraction, cfg.pairs);
  }
  if (spec.id == "mapping") return std::make_unique<MappingBlock>(cfg.camera, o.tracking, o.extraction, cfg.pairs);
  if (spec.id == "loop_detection") return std::make_unique<LoopBlock>(cfg);
  if (spec.id == "map_processing") return std::make_unique<MapProcessingBlock>(o.pose_graph);
  return nullptr;
}

}  // namespace adequa::hoofr::ocl
#endif
