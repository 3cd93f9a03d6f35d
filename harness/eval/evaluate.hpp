#pragma once
// `adequa eval`: one call that reads a ground truth and an estimate (trajectory, and/or a
// topological map with its loop closures), computes every metric that applies and returns them
// as an `adequa.eval/1` JSON document, with a text report for people.
#include <optional>
#include <string>

#include "harness/eval/metrics.hpp"

namespace adequa::eval {

struct EvalOptions {
  std::string gt;                 // trajectory file or dataset folder
  std::string est;                // trajectory file (optional when map/loops are given)
  TrajectoryFormat gt_format = TrajectoryFormat::Auto, est_format = TrajectoryFormat::Auto;
  std::string est_times;          // times.txt for a bare KITTI estimate
  AlignMode align = AlignMode::SE3;
  std::string up;                 // x|y|z|-x|-y|-z; default: -y for KITTI ground truth, else z
  double max_diff = 0.02, offset = 0;
  RpeOptions rpe;
  bool kitti = true;              // KITTI segment errors when the path is long enough
  std::string map_nodes;          // experiences.csv (frame,x,y)
  AlignMode map_align = AlignMode::Sim2;
  std::string loops;              // loops.csv (frame,matched_frame)
  std::string meta;               // meta.json with revisits (default: the gt folder's)
  double loop_radius = 5.0;       // metres
};

json evaluate(const EvalOptions& opt);
std::string format_report(const json& result);
// Data for scripts/plots/trajectory.py: top view of ground truth and aligned estimate.
json plot_data(const json& result);

Eigen::Vector3d parse_up(const std::string& s);

}  // namespace adequa::eval
