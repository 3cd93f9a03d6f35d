#include "algorithms/hoofr/loop.hpp"

#include <algorithm>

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

std::optional<LoopCandidate> LoopDetector::verify(const KeyFrame& q, const KeyFrame& m, LoopSearches& searches) const {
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
  if (!r.ok) return std::nullopt;
  LoopCandidate c;
  c.query = q.id;
  c.match = m.id;
  c.inliers = r.inliers;
  c.matches = int(ms.size());
  pose_to_array(r.pose, c.z);
  return c;
}

std::optional<LoopCandidate> LoopDetector::process(const KeyFrame& kf, LoopSearches& searches) {
  ++stats_.queries;
  const BowVector v = searches.words(kf.features.descriptors);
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
    ++stats_.candidates;
    consistent_ = (last_candidate_ >= 0 && std::abs(best - last_candidate_) <= opts_.group) ? consistent_ + 1 : 1;
    last_candidate_ = best;
    if (consistent_ >= opts_.consistency) {
      ++stats_.consistent;
      out = verify(kf, stored_[std::size_t(best)], searches);
      if (out) {
        out->score = best_score;
        ++stats_.verified;
        consistent_ = 0;
        last_candidate_ = -1;
        cooldown_ = opts_.cooldown;
      } else {
        ++stats_.rejected;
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

}  // namespace adequa::hoofr
