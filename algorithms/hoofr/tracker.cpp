#include "algorithms/hoofr/tracker.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace adequa::hoofr {

Eigen::Vector3d triangulate(const Camera& cam, double x, double y, double d) {
  const double z = cam.bf() / (d - cam.d_inf);
  return {(x - cam.cx) * z / cam.fx, (y - cam.cy) * z / cam.fy, z};
}

Eigen::Isometry3d pose_from_cv(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(R, r);
  cv::cv2eigen(tvec, t);
  Eigen::Isometry3d tcw = Eigen::Isometry3d::Identity();
  tcw.linear() = r;
  tcw.translation() = t;
  return tcw.inverse();
}

void pose_to_cv(const Eigen::Isometry3d& twc, cv::Mat& rvec, cv::Mat& tvec) {
  const Eigen::Isometry3d tcw = twc.inverse();
  cv::Mat R;
  Eigen::Matrix3d r = tcw.linear();
  Eigen::Vector3d t = tcw.translation();
  cv::eigen2cv(r, R);
  cv::Rodrigues(R, rvec);
  cv::eigen2cv(t, tvec);
}

PnpOutcome pnp_ransac(const Camera& cam, const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
                      const TrackerOptions& o) {
  PnpOutcome out;
  if (obj.size() < 6) return out;
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inl;
  // hoofr.md §3.5 step 3: EPnP inside RANSAC, 2 px, confidence 0.99. OpenCV seeds its RANSAC
  // generator with a constant, so the result depends only on the inputs (§3.8).
  const bool ok = cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, false, o.ransac_iterations,
                                     float(o.reprojection_px), o.confidence, inl, cv::SOLVEPNP_EPNP);
  if (!ok || int(inl.size()) < o.min_inliers) {
    out.inliers = int(inl.size());
    return out;
  }
  std::vector<cv::Point3f> io;
  std::vector<cv::Point2f> ii;
  for (int k : inl) {
    io.push_back(obj[std::size_t(k)]);
    ii.push_back(img[std::size_t(k)]);
  }
  cv::solvePnPRefineLM(io, ii, K, cv::noArray(), rvec, tvec);
  // Count the inliers of the refined pose.
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, cv::noArray(), proj);
  int n = 0;
  for (std::size_t k = 0; k < obj.size(); ++k) {
    const double dx = proj[k].x - img[k].x, dy = proj[k].y - img[k].y;
    if (dx * dx + dy * dy <= o.reprojection_px * o.reprojection_px) ++n;
  }
  out.inliers = n;
  out.ok = n >= o.min_inliers;
  out.pose = pose_from_cv(rvec, tvec);
  return out;
}

std::vector<MapPoint> Tracker::stereo_points(const FeatureSet& left, const FeatureSet& right, const cv::Mat& li,
                                             const cv::Mat& ri, ThreadPool* pool) const {
  return stereo_points(left, match_stereo(left, right, li, ri, cam_.fx, opts_.stereo, pool));
}

std::vector<MapPoint> Tracker::stereo_points(const FeatureSet& left, const std::vector<StereoMatch>& matches) const {
  std::vector<MapPoint> pts;
  for (const StereoMatch& m : matches) {
    const Keypoint& k = left.keypoints[std::size_t(m.left)];
    MapPoint p;
    if (!(double(m.disparity) - cam_.d_inf > 0)) continue;  // at or beyond infinity
    p.camera = triangulate(cam_, k.x, k.y, m.disparity);
    if (opts_.max_depth_baselines > 0 && p.camera.z() > opts_.max_depth_baselines * cam_.baseline) continue;
    p.descriptor = left.descriptors[std::size_t(m.left)];
    p.octave = k.octave;
    p.feature = m.left;
    pts.push_back(p);
  }
  return pts;
}

void Tracker::add_keyframe(std::int64_t frame, double ts, const Eigen::Isometry3d& pose, const FeatureSet& left,
                           std::vector<MapPoint> pts) {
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
  reference_tracked_ = -1;  // measured on the next tracked frame (keyframe decision, §3.5 step 4)
}

namespace {
// The searches on this unit's CPU (a cpu_pool's threads when given).
class CpuSearches final : public TrackerSearches {
 public:
  CpuSearches(const Camera& cam, const TrackerOptions& o, const FeatureSet& left, const FeatureSet* right, const cv::Mat& li,
              const cv::Mat& ri, ThreadPool* pool)
      : cam_(cam), o_(o), left_(left), right_(right), li_(li), ri_(ri), pool_(pool) {}
  std::vector<StereoMatch> stereo() override { return match_stereo(left_, *right_, li_, ri_, cam_.fx, o_.stereo, pool_); }
  std::vector<Match> grid(const std::vector<Descriptor>& qd, const std::vector<cv::Point2f>& qp, int cell) override {
    FeatureGrid grid(left_.keypoints, left_.width, left_.height, cell);
    return match_grid(qd, qp, left_, grid, o_.match, pool_);
  }
  std::vector<Match> bruteforce(const std::vector<Descriptor>& qd) override { return match_bruteforce(qd, left_.descriptors, o_.match, pool_); }

 private:
  const Camera& cam_;
  const TrackerOptions& o_;
  const FeatureSet& left_;
  const FeatureSet* right_;
  const cv::Mat &li_, &ri_;
  ThreadPool* pool_;
};
}  // namespace

FrameResult Tracker::track(std::int64_t frame, double ts, const FeatureSet& left, const FeatureSet* right,
                           const cv::Mat& li, const cv::Mat& ri, ThreadPool* pool) {
  CpuSearches s(cam_, opts_, left, right, li, ri, pool);
  return track(frame, ts, left, right && right->size() > 0, s);
}

FrameResult Tracker::track(std::int64_t frame, double ts, const FeatureSet& left, bool stereo, TrackerSearches& searches) {
  FrameResult r;
  r.frame = frame;
  std::vector<MapPoint> pts;
  if (stereo) pts = stereo_points(left, searches.stereo());
  r.stereo_points = int(pts.size());

  if (keyframes_.empty()) {
    // Initialisation needs a stereo pair with enough points; until then the frame is lost at the
    // origin.
    if (int(pts.size()) >= opts_.min_inliers) {
      add_keyframe(frame, ts, Eigen::Isometry3d::Identity(), left, std::move(pts));
      r.state = TrackState::tracking;
      r.new_keyframe = true;
      r.reference = 0;
      last_ = Eigen::Isometry3d::Identity();
      velocity_ = Eigen::Isometry3d::Identity();
      has_last_ = true;
    }
    r.pose = last_;
    return r;
  }

  // hoofr.md §3.5 step 2: constant-velocity prediction, projection of the local map's points,
  // grid-restricted search around each projection with the ratio test, EPnP-RANSAC.
  const Eigen::Isometry3d predicted = last_ * velocity_;
  const int first = std::max(0, int(keyframes_.size()) - opts_.local_keyframes);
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
  // A pose is trusted when PnP keeps enough inliers and they are a fair share of the matches:
  // a wrong pose found in a set of mostly wrong matches (a missed prediction at the start of a
  // turn, repeated facade textures) keeps a handful of inliers out of hundreds (measured: 21 of
  // 249 at frame 427 of block-l1-f500-v8-laps-n1-s7, 2.3 m off, where the right pose keeps ~800).
  auto trusted = [&](const PnpOutcome& p, int matches, int needed) {
    return p.ok && p.inliers >= needed && double(p.inliers) >= opts_.min_inlier_ratio * double(matches);
  };
  struct Attempt {
    PnpOutcome pnp;
    int matches = 0;
  };
  // Projection search around a pose with cells of `cell` pixels, then PnP.
  auto attempt = [&](const Eigen::Isometry3d& around, int cell) {
    const Eigen::Isometry3d tcw = around.inverse();
    std::vector<const MapPoint*> candidates;
    std::vector<Descriptor> qd;
    std::vector<cv::Point2f> qp;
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
    const std::vector<Match> matches = searches.grid(qd, qp, cell);
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    build(matches, candidates, obj, img);
    Attempt a;
    a.pnp = pnp_ransac(cam_, obj, img, opts_);
    a.matches = int(matches.size());
    return a;
  };
  Attempt best = attempt(predicted, opts_.grid_cell);
  const bool weak = !trusted(best.pnp, best.matches, opts_.min_tracked) ||
                    (last_inliers_ > 0 && double(best.pnp.inliers) < opts_.weak_fraction * double(last_inliers_));
  if (weak) {
    // The prediction missed (a turn starting, a speed change): search wider around it, then
    // again with the normal cells around the pose that the wide search found. The attempt
    // with the most inliers wins.
    const Attempt wide = attempt(predicted, opts_.grid_cell * opts_.wide_cell_factor);
    if (wide.pnp.ok) {
      const Attempt guided = attempt(wide.pnp.pose, opts_.grid_cell);
      const Attempt& w = guided.pnp.ok && guided.pnp.inliers >= wide.pnp.inliers ? guided : wide;
      if (!trusted(best.pnp, best.matches, opts_.min_tracked) || w.pnp.inliers > best.pnp.inliers) best = w;
    }
  }
  PnpOutcome pnp = best.pnp;
  pnp.ok = trusted(best.pnp, best.matches, opts_.min_tracked);
  r.matches = best.matches;
  bool relocalised = false;
  if (!pnp.ok) {
    // Relocalisation: brute-force matching against the last keyframes, no prediction. Without a
    // prediction to confirm it the pose needs more inliers.
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (int k = int(keyframes_.size()) - 1; k >= first && !pnp.ok; --k) {
      std::vector<const MapPoint*> src;
      std::vector<Descriptor> d;
      for (const MapPoint& p : keyframes_[std::size_t(k)].points) {
        src.push_back(&p);
        d.push_back(p.descriptor);
      }
      std::vector<Match> ms = searches.bruteforce(d);
      build(ms, src, obj, img);
      const PnpOutcome p = pnp_ransac(cam_, obj, img, opts_);
      if (trusted(p, int(ms.size()), opts_.min_relocalised)) {
        pnp = p;
        r.matches = int(ms.size());
        relocalised = true;
      }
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
  // hoofr.md §3.5 step 4: at least keyframe_interval frames, or the tracked points fall below
  // 0.75 x what the reference keyframe could track, provided there are at least min_inliers
  // inliers. A lost frame with a stereo pair starts a new keyframe at the predicted pose so that
  // tracking recovers.
  //
  // "What the reference keyframe could track" is ORB-SLAM2's nRefMatches: the reference
  // keyframe's points that are actually re-observed, not every point it triangulated. Comparing
  // with all stereo points (as this code first did) made every frame a keyframe: on a rendered
  // street about 93 % of the 2000 left keypoints have a stereo match, but the one-to-one,
  // ratio-tested projection search re-finds at most ~70 % of the keypoints and PnP keeps ~80 % of
  // those, so inliers / stereo points stays near 0.55 even between consecutive frames. Without
  // the covisibility bookkeeping ORB-SLAM2 uses to count re-observed points, the reference count
  // here is the inlier count of the first frame tracked after the keyframe was made (the same
  // local map, one frame of motion): the rule then fires when tracking has lost a quarter of
  // what it had just after the keyframe.
  //
  // A view that has turned keyframe_rotation_deg from the reference keyframe also makes one: in
  // a turn the local map leaves the image faster than the inlier count says.
  if (pnp.ok && reference_tracked_ < 0) reference_tracked_ = pnp.inliers;
  const double turned = Eigen::AngleAxisd((ref->pose.inverse() * r.pose).linear()).angle() * 180.0 / M_PI;
  const bool due = frame - last_keyframe_frame_ >= opts_.keyframe_interval ||
                   (reference_tracked_ > 0 && double(pnp.inliers) < opts_.keyframe_ratio * double(reference_tracked_)) ||
                   turned >= opts_.keyframe_rotation_deg;
  if (stereo && int(pts.size()) >= opts_.min_inliers && ((pnp.ok && due) || !pnp.ok)) {
    add_keyframe(frame, ts, r.pose, left, std::move(pts));
    r.new_keyframe = true;
  }
  ref = &keyframes_.back();
  r.reference = ref->id;
  r.relative = ref->pose.inverse() * r.pose;
  velocity_ = last_.inverse() * r.pose;
  last_ = r.pose;
  last_inliers_ = pnp.ok ? pnp.inliers : 0;
  return r;
}

void Tracker::apply_correction(const std::map<int, Eigen::Isometry3d>& poses) {
  if (poses.empty() || keyframes_.empty()) return;
  // The current pose follows the newest keyframe; the velocity is a relative motion and stays.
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

}  // namespace adequa::hoofr
