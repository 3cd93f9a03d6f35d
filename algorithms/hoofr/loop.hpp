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
  double exclude_seconds = 20;  // hoofr.md §3.6: exclude keyframes of the last 20 s
  double min_normalised = 0.3;  // score / score(previous keyframe)
  double min_score = 0.02;      // raw score floor
  int consistency = 3;          // consecutive keyframes agreeing on the place
  int group = 3;                // candidates within this many keyframe ids agree
  int min_inliers = 40;         // hoofr.md §3.6 project default
  int cooldown = 3;             // keyframes after an accepted loop before the next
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
  // Geometric verification alone (also used by tests): T_match^-1 T_query when accepted.
  std::optional<LoopCandidate> verify(const KeyFrame& query, const KeyFrame& match, ThreadPool* pool = nullptr) const;
  std::optional<LoopCandidate> verify(const KeyFrame& query, const KeyFrame& match, LoopSearches& searches) const;
  const LoopStats& stats() const { return stats_; }

 private:
  const Vocabulary* voc_;
  Camera cam_;
  LoopOptions opts_;
  TrackerOptions verify_;
  BowDatabase db_;
  std::vector<KeyFrame> stored_;  // by id
  int last_candidate_ = -1, consistent_ = 0, cooldown_ = 0;
  LoopStats stats_;
};

Eigen::Isometry3d pose_from_array(const double* a);
void pose_to_array(const Eigen::Isometry3d& p, double* a);

}  // namespace adequa::hoofr
