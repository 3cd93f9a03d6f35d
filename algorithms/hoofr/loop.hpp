#pragma once
// Loop detection (hoofr.md §3.6): bag-of-words query over earlier keyframes (recent ones
// excluded), normalisation by the score against the previous keyframe, temporal consistency over
// consecutive keyframes, then geometric verification by PnP-RANSAC of the candidate's stereo
// points against the query's keypoints.
#include <cstdint>
#include <optional>
#include <vector>

#include "algorithms/hoofr/tracker.hpp"
#include "algorithms/hoofr/vocabulary.hpp"

namespace adequa::hoofr {

struct LoopOptions {
  double exclude_seconds = 20;  // hoofr.md §3.6: exclude keyframes of the last 20 s ...
  // ... unless the path travelled since is this long: a figure-8 comes back to its middle road
  // after going round the other block, in less than 20 s at 12 m/s (the distance and drift
  // checks below keep a keyframe further back along the same street from closing).
  double exclude_path_m = 50;
  double min_normalised = 0.3;  // score / score(previous keyframe)
  double min_score = 0.02;      // raw score floor
  int consistency = 3;          // consecutive keyframes agreeing on the place
  int group = 3;                // candidates within this many keyframe ids agree
  int min_inliers = 40;         // hoofr.md §3.6 project default
  int cooldown = 3;             // keyframes after an accepted loop before the next
  // Geometric checks of issue 16 (a false closure wrecks the map; a missed one leaves drift):
  double min_inlier_ratio = 0.3;  // PnP inliers / brute-force matches
  int min_inliers_3d = 30;        // PnP inliers whose query stereo point lands on the match's point
  double max_distance_m = 5;      // a closure joins one place: measured |t| of T_match^-1 T_query
  // The correction a closure asks for (its measured relative pose against the keyframes'
  // dead-reckoned one) must be drift the tracker could have accumulated between the two
  // keyframes: at most max_drift_fraction of the path travelled plus min_drift_m, and
  // min_drift_deg plus drift_deg_per_100m per 100 m of path.
  double max_drift_fraction = 0.03;
  double min_drift_m = 1.0;
  double min_drift_deg = 3.0;
  double drift_deg_per_100m = 3.0;
  // Consecutive verified candidates must ask for the same correction (within these) before the
  // closure is accepted: one aliased view can pass the checks above, a run of them rarely does.
  double consistent_m = 1.0;
  double consistent_deg = 2.0;
};

// Flat record of an accepted loop (port "loop").
struct LoopCandidate {
  std::int32_t query = -1, match = -1;
  std::int32_t inliers = 0, matches = 0;
  double score = 0;
  double z[12] = {};  // T_match^-1 T_query, 3x4 row-major
};

struct LoopStats {
  int queries = 0, candidates = 0, consistent = 0, verified = 0, rejected = 0;
  int rejected_geometry = 0, rejected_3d = 0, rejected_distance = 0, rejected_drift = 0, rejected_inconsistent = 0;
};

// Loop detection's two data-parallel steps: the keyframe's bag of words and the brute-force
// verification search. The detector calls them through this interface so that another unit
// (the opencl Loop detection block) runs them while the detection logic stays this one.
class LoopSearches {
 public:
  virtual ~LoopSearches() = default;
  virtual BowVector words(const std::vector<Descriptor>& descriptors) = 0;
  virtual std::vector<Match> bruteforce(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train) = 0;
};

class LoopDetector {
 public:
  LoopDetector(const Vocabulary* vocabulary, Camera cam, LoopOptions opts, TrackerOptions verify)
      : voc_(vocabulary), cam_(cam), opts_(opts), verify_(verify) {}
  // Adds the keyframe to the database and returns an accepted loop, if any.
  std::optional<LoopCandidate> process(const KeyFrame& kf, ThreadPool* pool = nullptr);
  std::optional<LoopCandidate> process(const KeyFrame& kf, LoopSearches& searches);
  // Geometric verification alone (also used by tests): T_match^-1 T_query when the PnP, the
  // inlier ratio, the 3-D agreement and the distance checks pass; `why` names the failed check.
  std::optional<LoopCandidate> verify(const KeyFrame& query, const KeyFrame& match, ThreadPool* pool = nullptr) const;
  std::optional<LoopCandidate> verify(const KeyFrame& query, const KeyFrame& match, LoopSearches& searches,
                                      const char** why = nullptr) const;
  // Whether a measured T_match^-1 T_query is drift the tracker could have made: `odometry` is
  // the dead-reckoned T_match^-1 T_query and `path` the metres travelled between them.
  bool plausible(const Eigen::Isometry3d& measured, const Eigen::Isometry3d& odometry, double path) const;
  const LoopStats& stats() const { return stats_; }

 private:
  const Vocabulary* voc_;
  Camera cam_;
  LoopOptions opts_;
  TrackerOptions verify_;
  BowDatabase db_;
  std::vector<KeyFrame> stored_;  // by id
  // Dead reckoning per keyframe id: the product of the odometry edges (untouched by loop
  // corrections) and the path length travelled, both from the first keyframe.
  std::vector<Eigen::Isometry3d> reckoned_;
  std::vector<double> path_;
  int last_candidate_ = -1, consistent_ = 0, cooldown_ = 0;
  Eigen::Isometry3d last_correction_ = Eigen::Isometry3d::Identity();
  LoopStats stats_;
};

Eigen::Isometry3d pose_from_array(const double* a);
void pose_to_array(const Eigen::Isometry3d& p, double* a);

}  // namespace adequa::hoofr
