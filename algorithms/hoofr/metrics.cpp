#include "algorithms/hoofr/metrics.hpp"

#include <algorithm>
#include <cmath>

#include "harness/eval/metrics.hpp"

namespace adequa::hoofr {

json TrajectoryMetrics::to_json() const {
  return json{{"poses", poses},
              {"path_length_m", path_length},
              {"ate_rmse_m", ate_rmse},
              {"ate_percent_of_path", ate_percent},
              {"final_error_m", final_error},
              {"translation_error_percent", translation_percent},
              {"kitti_t_err_percent", kitti_t_err},
              {"kitti_r_err_deg_per_100m", kitti_r_err},
              {"kitti_segments", kitti_segments}};
}

TrajectoryMetrics evaluate_trajectory(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& est) {
  TrajectoryMetrics m;
  const std::size_t n = std::min(gt.size(), est.size());
  m.poses = n;
  if (n == 0) return m;
  std::vector<double> dist(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  m.path_length = dist[n - 1];
  m.final_error = (est[n - 1].translation() - gt[n - 1].translation()).norm();
  double acc = 0;
  int cnt = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (dist[i] > 0) {
      acc += (est[i].translation() - gt[i].translation()).norm() / dist[i];
      ++cnt;
    }
  m.translation_percent = cnt ? 100.0 * acc / cnt : 0.0;
  // §5.2 and §5.1 through harness/eval: SE(3) Horn/Umeyama alignment, then the KITTI devkit's
  // segment errors (every 10th frame, 100..800 m).
  std::vector<Eigen::Vector3d> model, data;
  for (std::size_t i = 0; i < n; ++i) {
    model.push_back(est[i].translation());
    data.push_back(gt[i].translation());
  }
  if (n >= 3) {
    const eval::Alignment a = eval::align_points(model, data, eval::AlignMode::SE3);
    double se = 0;
    for (std::size_t i = 0; i < n; ++i) se += (a.apply(model[i]) - data[i]).squaredNorm();
    m.ate_rmse = std::sqrt(se / double(n));
  }
  m.ate_percent = m.path_length > 0 ? 100.0 * m.ate_rmse / m.path_length : 0.0;
  const std::vector<Eigen::Isometry3d> g(gt.begin(), gt.begin() + std::ptrdiff_t(n)), e(est.begin(), est.begin() + std::ptrdiff_t(n));
  const eval::KittiResult k = eval::compute_kitti(g, e);
  m.kitti_segments = k.segments.size();
  if (m.kitti_segments) {
    m.kitti_t_err = k.t_err_percent;
    m.kitti_r_err = k.r_err_deg_per_100m;
  }
  return m;
}

json LoopEvaluation::to_json() const {
  return json{{"detections", detections}, {"true_positives", true_positives}, {"false_positives", false_positives},
              {"revisit_events", events},   {"events_detected", events_detected}, {"precision", precision},
              {"recall", recall}};
}

LoopEvaluation evaluate_loops(const std::vector<LoopPair>& loops, const std::vector<Eigen::Isometry3d>& gt,
                              const std::vector<std::int64_t>& revisit_frames, double max_translation, double max_rotation_deg) {
  LoopEvaluation e;
  // Revisit events: runs of consecutive frames (a gap of more than one frame starts a new one).
  std::vector<std::pair<std::int64_t, std::int64_t>> events;
  for (std::int64_t f : revisit_frames) {
    if (!events.empty() && f <= events.back().second + 1)
      events.back().second = f;
    else
      events.emplace_back(f, f);
  }
  e.events = int(events.size());
  std::vector<bool> hit(events.size(), false);
  for (const LoopPair& l : loops) {
    ++e.detections;
    const auto n = std::int64_t(gt.size());
    const bool known = l.query_frame >= 0 && l.match_frame >= 0 && l.query_frame < n && l.match_frame < n;
    bool ok = false;
    if (known) {
      const Eigen::Isometry3d truth = gt[std::size_t(l.match_frame)].inverse() * gt[std::size_t(l.query_frame)];
      const Eigen::Isometry3d err = truth.inverse() * l.relative;
      const double angle = Eigen::AngleAxisd(err.rotation()).angle() * 180.0 / 3.14159265358979323846;
      ok = err.translation().norm() <= max_translation && angle <= max_rotation_deg;
    }
    if (!ok) {
      ++e.false_positives;
      continue;
    }
    ++e.true_positives;
    for (std::size_t k = 0; k < events.size(); ++k)
      if (l.query_frame >= events[k].first && l.query_frame <= events[k].second) hit[k] = true;
  }
  e.events_detected = int(std::count(hit.begin(), hit.end(), true));
  e.precision = e.detections ? double(e.true_positives) / e.detections : 1.0;
  e.recall = e.events ? double(e.events_detected) / e.events : 1.0;
  return e;
}

}  // namespace adequa::hoofr
