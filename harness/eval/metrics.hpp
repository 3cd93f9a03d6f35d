#pragma once
// Accuracy metrics as the field computes them (hoofr.md §5): ATE after Horn/Umeyama alignment
// (SE(3), Sim(3), or planar), RPE (TUM's definition and pair order), the KITTI devkit's segment
// errors, and for topological maps the map error of experience positions and loop-closure
// precision/recall against the revisits a rendered dataset lists.
#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

#include "harness/eval/trajectory.hpp"
#include "harness/util/json.hpp"

namespace adequa::eval {

// Pairs (index in ground truth, index in estimate).
struct Association {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::string method;  // "index" or "timestamp"
  double max_diff = 0;
};
// By timestamp (TUM's greedy association, |t_gt − (t_est + offset)| < max_diff) when both have
// timestamps, else by index (then both must have the same number of poses). InputError when the
// lengths differ for index matching or no timestamps overlap.
Association associate(const Trajectory& gt, const Trajectory& est, double max_diff = 0.02, double offset = 0);

enum class AlignMode { None, SE3, Sim3, SE2, Sim2 };
AlignMode parse_align_mode(const std::string& s);  // none|se3|sim3|2d|2d-sim
std::string to_string(AlignMode m);

// x_data ≈ s·R·x_model + t.
struct Alignment {
  AlignMode mode = AlignMode::SE3;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double s = 1;
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return s * (R * p) + t; }
  json to_json() const;
};
// Horn/Umeyama (hoofr.md §5.2 step 3). For the planar modes the rotation is about `up` only and
// the fit uses the components perpendicular to it. InputError with fewer than 3 pairs (2 for
// planar) or a degenerate (collinear-free) set.
Alignment align_points(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& data, AlignMode mode,
                       const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

struct ErrorStats {
  std::size_t n = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;
  json to_json() const;
};
ErrorStats error_stats(const std::vector<double>& e);

struct AteResult {
  Alignment alignment;
  ErrorStats stats;
  std::vector<double> errors;  // per associated pair
  std::vector<Eigen::Vector3d> aligned_est, gt;
};
// Errors are 3-D distances, or in-plane distances for the planar modes.
AteResult compute_ate(const Trajectory& gt, const Trajectory& est, const Association& a, AlignMode mode,
                      const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

struct RpeOptions {
  double delta = 1;
  char unit = 'f';              // f: frames, s: seconds, m: metres of estimated path
  std::size_t max_pairs = 10000;
};
struct RpeResult {
  ErrorStats trans;    // metres
  ErrorStats rot_deg;  // degrees
  double delta = 1;
  char unit = 'f';
};
// TUM order: E = (Q_j⁻¹Q_i)⁻¹(P_j⁻¹P_i) (hoofr.md §5.3) over the associated pairs.
RpeResult compute_rpe(const Trajectory& gt, const Trajectory& est, const Association& a, const RpeOptions& opt);

struct KittiSegment {
  std::size_t first_frame = 0;
  double length = 0;
  double t_err = 0;  // metres per metre
  double r_err = 0;  // radians per metre
  double speed = 0;  // m/s at 10 Hz
};
struct KittiLength {
  double length;
  std::size_t n;
  double t_err_percent, r_err_deg_per_100m;
};
struct KittiResult {
  std::vector<KittiSegment> segments;
  std::vector<KittiLength> per_length;  // lengths with more than 2 segments
  double t_err_percent = 0, r_err_deg_per_100m = 0;
  double path_length = 0;
};
// The KITTI devkit's errors (hoofr.md §5.1) on index-matched pose lists of equal length.
KittiResult compute_kitti(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& est,
                          const std::vector<double>& lengths = {100, 200, 300, 400, 500, 600, 700, 800}, std::size_t step = 10);

// --- topological maps

struct MapNode {
  long long id = 0;
  std::size_t frame = 0;  // frame at which the experience was created
  double x = 0, y = 0;
};
// experiences.csv: header with at least frame,x,y (id optional).
std::vector<MapNode> read_map_nodes(const std::filesystem::path& path);

struct MapErrorResult {
  Alignment alignment;
  ErrorStats stats;
  std::size_t nodes = 0;
};
// Aligns node positions to the ground-truth positions of their creation frames (Sim(2) by
// default: a topological map has no metric scale of its own) and measures the residuals.
MapErrorResult compute_map_error(const std::vector<MapNode>& nodes, const Trajectory& gt, AlignMode mode = AlignMode::Sim2,
                                 const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

struct LoopDetection {
  std::size_t frame, matched_frame;
};
// loops.csv: header with at least frame,matched_frame.
std::vector<LoopDetection> read_loop_detections(const std::filesystem::path& path);
// Revisits of a rendered dataset's meta.json ("revisits": [{frame, first_visit_frame}]).
std::vector<LoopDetection> revisits_from_meta(const json& meta, const std::string& where);

struct LoopResult {
  std::size_t detections = 0, true_positives = 0, false_positives = 0;
  std::size_t revisit_frames = 0, recalled = 0;
  double precision = 0, recall = 0, radius = 0;
};
// A detection is right when the ground-truth positions of its two frames are within radius; a
// revisit frame is recalled when a right detection was made at it.
LoopResult loop_closure_pr(const std::vector<LoopDetection>& detections, const std::vector<LoopDetection>& revisits,
                           const Trajectory& gt, double radius);

}  // namespace adequa::eval
