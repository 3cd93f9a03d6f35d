#pragma once
// HOOFR-SLAM as a harness Algorithm (hoofr.md §3.3): Source -> Extraction L / R -> Mapping ->
// Loop detection -> Map processing -> (delay 1) Mapping, and a Sink that keeps the trajectory.
// Every block keeps its own state; the blocks exchange only the flat records of records.hpp.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/loop.hpp"
#include "algorithms/hoofr/metrics.hpp"
#include "algorithms/hoofr/pose_graph.hpp"
#include "algorithms/hoofr/records.hpp"
#include "algorithms/hoofr/tracker.hpp"
#include "harness/data/dataset.hpp"
#include "harness/exec/algorithm.hpp"

namespace adequa::hoofr {

struct HoofrOptions {
  std::string extractor = "hoofr";  // "hoofr" or "orb" (OpenCV ORB with the same budget)
  ExtractorOptions extraction;
  TrackerOptions tracking;
  LoopOptions loop;
  PoseGraphOptions pose_graph;
  std::string pairs;       // pair table file; "" = the shipped learnt table
  std::string vocabulary;  // vocabulary file; "" = the shipped one; "none" = no loop detection
  std::int64_t max_frames = -1;
  // Keys of `adequa run --set` / AlgorithmOptions::extra: extractor, nfeatures, fast_threshold,
  // bucketing, pairs, vocabulary, frames, min_inliers, loop_min_inliers. InputError on others.
  static HoofrOptions from_json(const json& extra);
};

// One interface over HOOFR and ORB, so that every result can be put beside ORB's.
class FeatureExtractor {
 public:
  virtual ~FeatureExtractor() = default;
  virtual FeatureSet extract(const cv::Mat& image, ThreadPool* pool) const = 0;
  virtual std::string name() const = 0;
};
std::unique_ptr<FeatureExtractor> make_extractor(const std::string& kind, const ExtractorOptions& opts,
                                                 const std::vector<int>& pairs);

// What the Sink keeps of a run.
struct RunLog {
  std::vector<FramePose> frames;
  std::map<int, Eigen::Isometry3d> keyframes;  // latest pose per keyframe id
  std::map<int, std::int64_t> keyframe_frame;
  std::vector<std::pair<int, int>> odometry_edges;
  std::vector<LoopCandidate> loops;
  int lost = 0, relocalised = 0;
  // Timestamp and ground truth per frame, noted by the Source so that outputs need no second
  // pass over the images.
  std::map<std::int64_t, double> timestamps;
  std::map<std::int64_t, Eigen::Isometry3d> ground_truth;
};

class HoofrSlam final : public Algorithm {
 public:
  // dataset: a stereo dataset with calibration (InputError naming calib.txt otherwise); null for
  // the graph only (AlgorithmOptions::graph_only), its edges sized for a KITTI image.
  HoofrSlam(HoofrOptions opts, std::shared_ptr<const Dataset> dataset);
  const Graph& graph() const override { return graph_; }
  std::int64_t frames_available() const override;
  void begin_run(int run) override;
  std::unique_ptr<BlockImpl> make_block(const BlockSpec& block, Unit& unit) override;
  void end_run(int run, const std::filesystem::path& out, bool complete) override;
  json summary() const override;
  // The founding paper's CPU-GPU mapping (paper-tables.md, Table VI): Mapping and Loop detection
  // on the platform's first opencl unit, everything else on its first cpu unit.
  std::optional<Mapping> accel_mapping(const Platform& platform) const override;

  const RunLog& log() const { return *log_; }
  // Final T_wc of every processed frame: its reference keyframe's latest pose times its
  // relative pose (hoofr.md §3.5 step 6), so that loop corrections reach every frame.
  std::vector<Eigen::Isometry3d> trajectory() const;
  const Camera& camera() const { return cam_; }

 private:
  static constexpr std::uint64_t kNominalWidth = 1241, kNominalHeight = 376;  // KITTI's left camera
  void build_graph(std::uint64_t image_pixels);
  HoofrOptions opts_;
  std::shared_ptr<const Dataset> dataset_;
  Camera cam_;
  std::vector<int> pairs_;
  std::shared_ptr<const Vocabulary> vocabulary_;
  Graph graph_;
  std::shared_ptr<RunLog> log_;
};

}  // namespace adequa::hoofr
