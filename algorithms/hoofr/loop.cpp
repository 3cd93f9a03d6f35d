#include "algorithms/hoofr/loop.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace adequa::hoofr {

Eigen::Isometry3d pose_from_array(const double* a) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.linear()(r, c) = a[r * 4 + c];
    p.translation()(r) = a[r * 4 + 3];
  }
  return p;
}

void pose_to_array(const Eigen::Isometry3d& p, double* a) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) a[r * 4 + c] = p.linear()(r, c);
    a[r * 4 + 3] = p.translation()(r);
  }
}

namespace {
// The two searches on this unit's CPU (a cpu_pool's threads when given).
class CpuLoopSearches final : public LoopSearches {
 public:
  CpuLoopSearches(const Vocabulary* voc, const MatchOptions& o, ThreadPool* pool) : voc_(voc), o_(o), pool_(pool) {}
  BowVector words(const std::vector<Descriptor>& d) override { return voc_->transform(d); }
  std::vector<Match> bruteforce(const std::vector<Descriptor>& q, const std::vector<Descriptor>& t) override {
    return match_bruteforce(q, t, o_, pool_);
  }

 private:
  const Vocabulary* voc_;
  const MatchOptions& o_;
  ThreadPool* pool_;
};
}  // namespace

std::optional<LoopCandidate> LoopDetector::verify(const KeyFrame& q, const KeyFrame& m, ThreadPool* pool) const {
  CpuLoopSearches s(voc_, verify_.match, pool);
  return verify(q, m, s);
}

std::optional<LoopCandidate> LoopDetector::process(const KeyFrame& kf, ThreadPool* pool) {
  CpuLoopSearches s(voc_, verify_.match, pool);
  return process(kf, s);
}

std::optional<LoopCandidate> LoopDetector::verify(const KeyFrame& q, const KeyFrame& m, LoopSearches& searches, const char** why) const {
  auto fail = [&](const char* w) {
    if (why) *why = w;
    return std::nullopt;
  };
  std::vector<Descriptor> d;
  for (const MapPoint& p : m.points) d.push_back(p.descriptor);
  const std::vector<Match> ms = searches.bruteforce(d, q.features.descriptors);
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
  // PnP in the candidate's camera frame gives the query camera's pose there: T_m^-1 T_q.
  const PnpOutcome r = pnp_ransac(cam_, obj, img, o);
  if (!r.ok) return fail("geometry");
  if (double(r.inliers) < opts_.min_inlier_ratio * double(ms.size())) return fail("geometry");
  // The query keyframe's own stereo points must land on the match's points: PnP uses only the
  // match's depth, so a flat repeated facade seen at another place can fit it; the query's
  // depth is a second, independent measurement of the same geometry.
  std::vector<int> point_of(q.features.size(), -1);
  for (std::size_t i = 0; i < q.points.size(); ++i)
    if (q.points[i].feature >= 0 && std::size_t(q.points[i].feature) < point_of.size()) point_of[std::size_t(q.points[i].feature)] = int(i);
  const Eigen::Isometry3d tqm = r.pose.inverse();
  int agree = 0;
  for (const Match& x : ms) {
    const Eigen::Vector3d& Xm = m.points[std::size_t(x.query)].camera;
    const Eigen::Vector3d c = tqm * Xm;
    if (c.z() <= 0.1) continue;
    const Keypoint& k = q.features.keypoints[std::size_t(x.train)];
    const double du = cam_.fx * c.x() / c.z() + cam_.cx - k.x, dv = cam_.fy * c.y() / c.z() + cam_.cy - k.y;
    if (du * du + dv * dv > verify_.reprojection_px * verify_.reprojection_px) continue;
    const int pi = point_of[std::size_t(x.train)];
    if (pi < 0) continue;
    // Stereo depth error grows as z^2 / (b f): 3 sigma of a 0.5 px disparity error, plus 0.2 m.
    const Eigen::Vector3d& Xq = q.points[std::size_t(pi)].camera;
    const double tol = 0.2 + 1.5 * Xq.z() * Xq.z() / cam_.bf();
    if ((r.pose * Xq - Xm).norm() <= tol) ++agree;
  }
  if (agree < opts_.min_inliers_3d) return fail("3d");
  if (r.pose.translation().norm() > opts_.max_distance_m) return fail("distance");
  LoopCandidate c;
  c.query = q.id;
  c.match = m.id;
  c.inliers = r.inliers;
  c.matches = int(ms.size());
  pose_to_array(r.pose, c.z);
  return c;
}

bool LoopDetector::plausible(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& odometry, double path) const {
  const Eigen::Isometry3d e = odometry.inverse() * measured;
  const double metres = e.translation().norm();
  const double deg = Eigen::AngleAxisd(e.linear()).angle() * 180.0 / M_PI;
  return metres <= opts_.min_drift_m + opts_.max_drift_fraction * path &&
         deg <= opts_.min_drift_deg + opts_.drift_deg_per_100m * path / 100.0;
}

std::optional<LoopCandidate> LoopDetector::process(const KeyFrame& kf, LoopSearches& searches) {
  ++stats_.queries;
  const BowVector v = searches.words(kf.features.descriptors);
  // Dead reckoning of this keyframe.
  Eigen::Isometry3d reckoned = Eigen::Isometry3d::Identity();
  double path = 0;
  if (kf.previous >= 0 && std::size_t(kf.previous) < reckoned_.size()) {
    reckoned = reckoned_[std::size_t(kf.previous)] * kf.odometry;
    path = path_[std::size_t(kf.previous)] + kf.odometry.translation().norm();
  }
  if (reckoned_.size() <= std::size_t(kf.id)) {
    reckoned_.resize(std::size_t(kf.id) + 1, Eigen::Isometry3d::Identity());
    path_.resize(std::size_t(kf.id) + 1, 0.0);
  }
  reckoned_[std::size_t(kf.id)] = reckoned;
  path_[std::size_t(kf.id)] = path;

  std::optional<LoopCandidate> out;
  int best = -1;
  double best_score = 0;
  if (!stored_.empty() && cooldown_ == 0) {
    const double prev = bow_score(v, *db_.get(stored_.back().id));
    for (const auto& [id, s] : db_.query(v)) {
      const KeyFrame& c = stored_[std::size_t(id)];
      if (kf.timestamp - c.timestamp < opts_.exclude_seconds && path - path_[std::size_t(id)] < opts_.exclude_path_m) continue;
      if (s < opts_.min_score || (prev > 0 && s / prev < opts_.min_normalised)) continue;
      // Only places the dead reckoning could have drifted from: a closure joins keyframes at
      // most max_distance_m apart, and the correction is bounded by the drift (plausible()).
      const double travelled = path - path_[std::size_t(id)];
      const double apart = (reckoned_[std::size_t(id)].inverse() * reckoned).translation().norm();
      if (apart > opts_.max_distance_m + opts_.min_drift_m + opts_.max_drift_fraction * travelled) continue;
      if (s > best_score) {
        best_score = s;
        best = id;
      }
    }
  }
  if (cooldown_ > 0) --cooldown_;
  if (last_candidate_ >= 0 && kf.id - last_candidate_ > opts_.group) consistent_ = 0;  // the run of verified candidates broke
  if (best >= 0) {
    ++stats_.candidates;
    const char* why = "";
    std::optional<LoopCandidate> c = verify(kf, stored_[std::size_t(best)], searches, &why);
    if (!c) {
      ++stats_.rejected;
      if (std::string(why) == "geometry") ++stats_.rejected_geometry;
      if (std::string(why) == "3d") ++stats_.rejected_3d;
      if (std::string(why) == "distance") ++stats_.rejected_distance;
    } else {
      const Eigen::Isometry3d measured = pose_from_array(c->z);
      const Eigen::Isometry3d odometry = reckoned_[std::size_t(best)].inverse() * reckoned;
      if (!plausible(measured, odometry, path - path_[std::size_t(best)])) {
        ++stats_.rejected;
        ++stats_.rejected_drift;
      } else {
        ++stats_.verified;
        // The world-frame correction this closure asks for: it moves the dead-reckoned query to
        // where the match's dead-reckoned pose and the measurement put it.
        const Eigen::Isometry3d correction = reckoned_[std::size_t(best)] * measured * reckoned.inverse();
        bool agrees = false;
        if (consistent_ > 0) {
          const Eigen::Isometry3d a = last_correction_ * reckoned, b = correction * reckoned;
          const double dm = (a.translation() - b.translation()).norm();
          const double dd = Eigen::AngleAxisd((a.linear().transpose() * b.linear())).angle() * 180.0 / M_PI;
          agrees = dm <= opts_.consistent_m && dd <= opts_.consistent_deg;
          if (!agrees) ++stats_.rejected_inconsistent;
        }
        consistent_ = agrees ? consistent_ + 1 : 1;
        last_correction_ = correction;
        last_candidate_ = kf.id;
        if (consistent_ >= opts_.consistency) {
          ++stats_.consistent;
          out = c;
          out->score = best_score;
          consistent_ = 0;
          last_candidate_ = -1;
          cooldown_ = opts_.cooldown;
        }
      }
    }
  }
  db_.add(kf.id, v);
  if (int(stored_.size()) != kf.id) stored_.resize(std::size_t(kf.id));
  stored_.push_back(kf);
  return out;
}

}  // namespace adequa::hoofr
