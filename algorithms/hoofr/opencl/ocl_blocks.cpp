// HOOFR-SLAM's opencl blocks. Extraction runs on the device except its two cuts (ocl_hoofr.hpp).
// Mapping and Loop detection are partly sequential: their data-parallel searches (stereo
// matching, grid-restricted and brute-force Hamming matching, vocabulary words) run as kernels on
// the inputs that already sit on the device; prediction, PnP-RANSAC, the keyframe decision, the
// keyframe store, the database query and the consistency rule run on the host, with the same
// code paths as the cpu blocks (OclTracker and OclLoopDetector mirror Tracker::track and
// LoopDetector::process step for step; only the searches are swapped).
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

// Tracker::track with the searches on the device (see the file comment). Keep in step with
// tracker.cpp: tests/hoofr_opencl runs both on the same sequence and requires the same poses.
class OclTracker {
 public:
  OclTracker(Camera cam, TrackerOptions o, Kernels& k) : cam_(cam), opts_(o), m_(k) {}

  struct DeviceFrame {
    cl_mem left = nullptr, right = nullptr;  // feature records
    int nl = 0, nr = 0;
    cl_mem limg = nullptr, rimg = nullptr;   // image records (header + pixels)
    int w = 0, h = 0;
  };

  std::vector<MapPoint> stereo_points(const FeatureSet& left, const DeviceFrame& d) {
    std::vector<MapPoint> pts;
    for (const StereoMatch& m : m_.stereo(d.left, d.nl, d.right, d.nr, d.limg, sizeof(ImageHeader), d.rimg, sizeof(ImageHeader), d.w, d.h,
                                          cam_.fx, opts_.stereo)) {
      const Keypoint& k = left.keypoints[std::size_t(m.left)];
      MapPoint p;
      p.camera = triangulate(cam_, k.x, k.y, m.disparity);
      if (opts_.max_depth_baselines > 0 && p.camera.z() > opts_.max_depth_baselines * cam_.baseline) continue;
      p.descriptor = left.descriptors[std::size_t(m.left)];
      p.octave = k.octave;
      p.feature = m.left;
      pts.push_back(p);
    }
    return pts;
  }

  FrameResult track(std::int64_t frame, double ts, const FeatureSet& left, const DeviceFrame& d, bool stereo) {
    FrameResult r;
    r.frame = frame;
    std::vector<MapPoint> pts;
    if (stereo) pts = stereo_points(left, d);
    r.stereo_points = int(pts.size());
    if (keyframes_.empty()) {
      if (int(pts.size()) >= opts_.min_inliers) {
        add_keyframe(frame, ts, Eigen::Isometry3d::Identity(), left, std::move(pts));
        r.state = TrackState::tracking;
        r.new_keyframe = true;
        r.reference = 0;
        last_ = Eigen::Isometry3d::Identity();
        velocity_ = Eigen::Isometry3d::Identity();
      }
      r.pose = last_;
      return r;
    }
    const Eigen::Isometry3d predicted = last_ * velocity_;
    const Eigen::Isometry3d tcw = predicted.inverse();
    std::vector<const MapPoint*> candidates;
    std::vector<Descriptor> qd;
    std::vector<cv::Point2f> qp;
    const int first = std::max(0, int(keyframes_.size()) - opts_.local_keyframes);
    for (int k = first; k < int(keyframes_.size()); ++k)
      for (const MapPoint& p : keyframes_[std::size_t(k)].points) {
        const Eigen::Vector3d c = tcw * p.world;
        if (c.z() <= 0.1) continue;
        const double u = cam_.fx * c.x() / c.z() + cam_.cx, v = cam_.fy * c.y() / c.z() + cam_.cy;
        if (u < 0 || v < 0 || u >= left.width || v >= left.height) continue;
        candidates.push_back(&p);
        qd.push_back(p.descriptor);
        qp.emplace_back(float(u), float(v));
      }
    // The left features' descriptors are on the device already, at word 4 + 4 n of the record.
    const std::size_t desc_words = 4 + 4 * std::size_t(d.nl);
    std::vector<Match> matches = m_.grid(qd, qp, left, d.left, desc_words, opts_.grid_cell, opts_.match);
    auto build = [&](const std::vector<Match>& ms, const std::vector<const MapPoint*>& src, std::vector<cv::Point3f>& obj,
                     std::vector<cv::Point2f>& img) {
      obj.clear();
      img.clear();
      for (const Match& m : ms) {
        const Eigen::Vector3d& X = src[std::size_t(m.query)]->world;
        obj.emplace_back(float(X.x()), float(X.y()), float(X.z()));
        const Keypoint& k = left.keypoints[std::size_t(m.train)];
        img.emplace_back(k.x, k.y);
      }
    };
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    build(matches, candidates, obj, img);
    PnpOutcome pnp = pnp_ransac(cam_, obj, img, opts_);
    r.matches = int(matches.size());
    bool relocalised = false;
    if (!pnp.ok) {
      for (int k = int(keyframes_.size()) - 1; k >= first && !pnp.ok; --k) {
        std::vector<const MapPoint*> src;
        std::vector<Descriptor> dd;
        for (const MapPoint& p : keyframes_[std::size_t(k)].points) {
          src.push_back(&p);
          dd.push_back(p.descriptor);
        }
        std::vector<Match> ms = m_.bruteforce(dd, d.left, desc_words, d.nl, opts_.match);
        build(ms, src, obj, img);
        pnp = pnp_ransac(cam_, obj, img, opts_);
        r.matches = int(ms.size());
        relocalised = pnp.ok;
      }
    }
    r.inliers = pnp.inliers;
    const KeyFrame* ref = &keyframes_.back();
    if (pnp.ok) {
      r.pose = pnp.pose;
      r.state = relocalised ? TrackState::relocalised : TrackState::tracking;
    } else {
      r.pose = predicted;
      r.state = TrackState::lost;
    }
    // The keyframe rule of tracker.cpp: the reference count is the inlier count of the first
    // frame tracked after the newest keyframe.
    if (pnp.ok && reference_tracked_ < 0) reference_tracked_ = pnp.inliers;
    const bool due = frame - last_keyframe_frame_ >= opts_.keyframe_interval ||
                     (reference_tracked_ > 0 && double(pnp.inliers) < opts_.keyframe_ratio * double(reference_tracked_));
    if (stereo && int(pts.size()) >= opts_.min_inliers && ((pnp.ok && due) || !pnp.ok)) {
      add_keyframe(frame, ts, r.pose, left, std::move(pts));
      r.new_keyframe = true;
    }
    ref = &keyframes_.back();
    r.reference = ref->id;
    r.relative = ref->pose.inverse() * r.pose;
    velocity_ = last_.inverse() * r.pose;
    last_ = r.pose;
    return r;
  }

  void apply_correction(const std::map<int, Eigen::Isometry3d>& poses) {
    if (poses.empty() || keyframes_.empty()) return;
    const KeyFrame& newest = keyframes_.back();
    const Eigen::Isometry3d rel = newest.pose.inverse() * last_;
    for (KeyFrame& kf : keyframes_) {
      auto it = poses.find(kf.id);
      if (it == poses.end()) continue;
      const Eigen::Isometry3d delta = it->second * kf.pose.inverse();
      for (MapPoint& p : kf.points) p.world = delta * p.world;
      kf.pose = it->second;
    }
    last_ = keyframes_.back().pose * rel;
  }
  const std::vector<KeyFrame>& keyframes() const { return keyframes_; }

 private:
  void add_keyframe(std::int64_t frame, double ts, const Eigen::Isometry3d& pose, const FeatureSet& left, std::vector<MapPoint> pts) {
    KeyFrame kf;
    kf.id = int(keyframes_.size());
    kf.frame = frame;
    kf.timestamp = ts;
    kf.pose = pose;
    kf.features = left;
    for (MapPoint& p : pts) p.world = pose * p.camera;
    kf.points = std::move(pts);
    if (!keyframes_.empty()) {
      kf.previous = keyframes_.back().id;
      kf.odometry = keyframes_.back().pose.inverse() * pose;
    }
    keyframes_.push_back(std::move(kf));
    last_keyframe_frame_ = frame;
    reference_tracked_ = -1;
  }

  Camera cam_;
  TrackerOptions opts_;
  OclMatcher m_;
  std::vector<KeyFrame> keyframes_;
  Eigen::Isometry3d last_ = Eigen::Isometry3d::Identity(), velocity_ = Eigen::Isometry3d::Identity();
  std::int64_t last_keyframe_frame_ = 0;
  int reference_tracked_ = -1;
};

class MappingBlock final : public BlockImpl {
 public:
  MappingBlock(Camera cam, TrackerOptions o, ExtractorOptions eo, std::vector<int> pairs) : cam_(cam), o_(o), eo_(eo), pairs_(std::move(pairs)) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up(*k_, eo_, pairs_);
    t_ = std::make_unique<OclTracker>(cam_, o_, *k_);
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
    OclTracker::DeviceFrame d;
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
    const FrameResult r = t_->track(ctx.frame(), lh.timestamp, lf, d, have_right && d.nr > 0);
    FramePose fp;
    fp.frame = r.frame;
    fp.reference = r.reference;
    fp.state = std::uint8_t(r.state);
    fp.new_keyframe = r.new_keyframe;
    fp.matches = r.matches;
    fp.inliers = r.inliers;
    fp.stereo_points = r.stereo_points;
    pose_to_array(r.pose, fp.pose);
    pose_to_array(r.relative, fp.relative);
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
  std::unique_ptr<OclTracker> t_;
};

// LoopDetector::process and verify with the vocabulary words and the verification search on the
// device. Keep in step with loop.cpp.
class OclLoopDetector {
 public:
  OclLoopDetector(Kernels& k, const Vocabulary& v, const std::filesystem::path& file, Camera cam, LoopOptions lo, TrackerOptions to)
      : voc_(k, v, file), m_(k), cam_(cam), opts_(lo), verify_(to) {}

  std::optional<LoopCandidate> verify(const KeyFrame& q, const KeyFrame& m) {
    std::vector<Descriptor> d;
    for (const MapPoint& p : m.points) d.push_back(p.descriptor);
    const std::vector<Match> ms = m_.bruteforce(d, q.features.descriptors, verify_.match);
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (const Match& x : ms) {
      const Eigen::Vector3d& X = m.points[std::size_t(x.query)].camera;
      obj.emplace_back(float(X.x()), float(X.y()), float(X.z()));
      const Keypoint& k = q.features.keypoints[std::size_t(x.train)];
      img.emplace_back(k.x, k.y);
    }
    TrackerOptions o = verify_;
    o.min_inliers = opts_.min_inliers;
    const PnpOutcome r = pnp_ransac(cam_, obj, img, o);
    if (!r.ok) return std::nullopt;
    LoopCandidate c;
    c.query = q.id;
    c.match = m.id;
    c.inliers = r.inliers;
    c.matches = int(ms.size());
    pose_to_array(r.pose, c.z);
    return c;
  }

  std::optional<LoopCandidate> process(const KeyFrame& kf) {
    const BowVector v = voc_.transform(kf.features.descriptors);
    std::optional<LoopCandidate> out;
    int best = -1;
    double best_score = 0;
    if (!stored_.empty() && cooldown_ == 0) {
      const double prev = bow_score(v, *db_.get(stored_.back().id));
      for (const auto& [id, s] : db_.query(v)) {
        const KeyFrame& c = stored_[std::size_t(id)];
        if (kf.timestamp - c.timestamp < opts_.exclude_seconds) continue;
        if (s < opts_.min_score || (prev > 0 && s / prev < opts_.min_normalised)) continue;
        if (s > best_score) {
          best_score = s;
          best = id;
        }
      }
    }
    if (cooldown_ > 0) --cooldown_;
    if (best >= 0) {
      consistent_ = (last_candidate_ >= 0 && std::abs(best - last_candidate_) <= opts_.group) ? consistent_ + 1 : 1;
      last_candidate_ = best;
      if (consistent_ >= opts_.consistency) {
        out = verify(kf, stored_[std::size_t(best)]);
        if (out) {
          out->score = best_score;
          consistent_ = 0;
          last_candidate_ = -1;
          cooldown_ = opts_.cooldown;
        }
      }
    } else {
      consistent_ = 0;
      last_candidate_ = -1;
    }
    db_.add(kf.id, v);
    if (int(stored_.size()) != kf.id) stored_.resize(std::size_t(kf.id));
    stored_.push_back(kf);
    return out;
  }

 private:
  OclVocabulary voc_;
  OclMatcher m_;
  Camera cam_;
  LoopOptions opts_;
  TrackerOptions verify_;
  BowDatabase db_;
  std::vector<KeyFrame> stored_;
  int last_candidate_ = -1, consistent_ = 0, cooldown_ = 0;
};

class LoopBlock final : public BlockImpl {
 public:
  explicit LoopBlock(const OclConfig& c) : c_(c), options_(*c.options) {}
  void prepare(BlockContext& ctx) override {
    k_ = std::make_unique<Kernels>(ocl_unit(ctx));
    warm_up(*k_, options_.extraction, c_.pairs);
    if (c_.vocabulary)
      det_ = std::make_unique<OclLoopDetector>(*k_, *c_.vocabulary, c_.vocabulary_file, c_.camera, options_.loop, options_.tracking);
  }
  void process(BlockContext& ctx) override {
    const auto kb = read_input(*k_, ctx.input("keyframe"));
    std::optional<LoopCandidate> c;
    if (!kb.empty() && det_) c = det_->process(unpack_keyframe(kb));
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
  std::unique_ptr<OclLoopDetector> det_;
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
  return nullptr;
}

}  // namespace adequa::hoofr::ocl
#endif
