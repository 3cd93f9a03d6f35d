#include "algorithms/ratslam/algorithm.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>

#include "algorithms/ratslam/alignment.hpp"
#include "algorithms/ratslam/opencl/opencl_blocks.hpp"
#include "harness/eval/trajectory.hpp"
#include "harness/model/paper_mapping.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"

namespace adequa::ratslam {
namespace fs = std::filesystem;

RatSlamAlgorithm::RatSlamAlgorithm(Config config, std::shared_ptr<const Dataset> dataset)
    : config_(std::move(config)), dataset_(std::move(dataset)) {
  int w = config_.image_width, h = config_.image_height;
  if (dataset_) {
    if (dataset_->size() == 0) throw InputError(dataset_->path(), "no frames", "a dataset with at least one frame");
    if (!config_.use_visual_odometry && !dataset_->has_odometry())
      throw InputError(dataset_->path(), "no odometry (odometry.csv)",
                       "wheel odometry, since preset " + config_.name + " has odometry_source \"dataset\" (use \"vo\" otherwise)");
    Frame f0 = dataset_->frame(0);
    w = f0.left.cols;
    h = f0.left.rows;
    check_image_size(config_, w, h, dataset_->path() + " (frame 0, " + std::to_string(w) + "x" + std::to_string(h) + ")");
  }
  graph_ = build_graph(config_, w, h);
}

void RatSlamAlgorithm::begin_run(int) {}

std::unique_ptr<BlockImpl> RatSlamAlgorithm::make_block(const BlockSpec& block, Unit& unit) {
  // The Sink is made once per run: it starts the run's record (whatever the order of begin_run
  // and the factory calls).
  if (block.id == "Sink") current_ = std::make_shared<RunRecord>();
  if (unit.kind() == "opencl") return make_opencl_block(block.id, config_);
  return make_ratslam_block(block.id, unit.kind(), config_, dataset_, current_);
}

std::optional<Mapping> RatSlamAlgorithm::accel_mapping(const Platform& p) const {
  // The paper's CPU-GPU version (Fig. 6: every FB on the GPU) is data, defined once:
  // profiles/paper/ratslam-paper.mapping.json.
  return paper_accel_mapping("ratslam", graph_, p);
}

void RatSlamAlgorithm::end_run(int, const fs::path& out, bool complete) {
  if (!complete || !current_) return;  // an interrupted or failed run writes nothing
  last_complete_ = current_;
  write_outputs(*last_complete_, out);
}

const RunRecord& RatSlamAlgorithm::record() const {
  static const RunRecord empty;
  if (last_complete_) return *last_complete_;
  return current_ ? *current_ : empty;
}

json RatSlamAlgorithm::summary() const { return metrics(record()); }

namespace {
struct Errors {
  bool valid = false;
  double map = 0, odometry = 0;
  Similarity2D map_fit, odo_fit;
};
Errors compute_errors(const RunRecord& r) {
  std::vector<Eigen::Vector2d> m, o, g;
  for (const FrameRecord& f : r.frames) {
    if (!f.truth.valid || !f.has_experience || f.experience >= r.nodes.size()) continue;
    const Experience& e = r.nodes[f.experience];
    m.emplace_back(e.x, e.y);
    o.emplace_back(f.odometry.x, f.odometry.y);
    g.emplace_back(f.truth.x, f.truth.y);
  }
  Errors e;
  if (g.size() < 3) return e;
  e.valid = true;
  e.map = aligned_rmse(m, g, &e.map_fit);
  e.odometry = aligned_rmse(o, g, &e.odo_fit);
  return e;
}
}  // namespace

json RatSlamAlgorithm::metrics(const RunRecord& r) const {
  json j;
  j["templates"] = r.templates;
  j["experiences"] = r.nodes.size();
  j["links"] = r.links.size();
  j["loop_closures"] = r.last_state.loop_closures;
  j["frames"] = r.frames.size();
  j["preset"] = config_.name;
  j["behaviour"] = config_.behaviour.compat ? "openratslam" : "fixed";
  if (config_.em.goal_every_frames > 0)
    j["goals"] = {{"set", r.nav.goals_set}, {"reached", r.nav.reached}, {"timed_out", r.nav.timed_out}, {"unreachable", r.nav.unreachable}};
  Errors e = compute_errors(r);
  if (e.valid) {
    j["map_error_m"] = e.map;
    j["odometry_error_m"] = e.odometry;
  }
  return j;
}

void RatSlamAlgorithm::write_outputs(const RunRecord& r, const fs::path& out) const {
  ensure_writable_dir(out);
  ordered_json m;
  m["format"] = "adequa.ratslam-map/1";
  m["preset"] = config_.name;
  m["behaviour"] = config_.behaviour.compat ? "openratslam" : "fixed";
  m["current"] = r.last_state.current;
  m["nodes"] = ordered_json::array();
  for (std::size_t i = 0; i < r.nodes.size(); ++i) {
    const Experience& e = r.nodes[i];
    m["nodes"].push_back({{"id", i}, {"x", e.x}, {"y", e.y}, {"th", e.th}, {"template", e.vt}, {"frame", e.frame}});
  }
  m["links"] = ordered_json::array();
  for (const Link& l : r.links)
    m["links"].push_back({{"from", l.from}, {"to", l.to}, {"d", l.d}, {"h", l.h}, {"f", l.f}, {"t", l.t}});
  write_file_atomic(out / "experience_map.json", dump_pretty(m));

  // Trajectories: per frame, the (final, relaxed) pose of the frame's current experience, and
  // the dead-reckoned odometry; planar poses embedded with z = 0.
  auto planar = [](double x, double y, double th) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, 0);
    return T;
  };
  eval::Trajectory tm, to;
  tm.has_stamps = to.has_stamps = true;
  for (const FrameRecord& f : r.frames) {
    to.stamps.push_back(f.time);
    to.poses.push_back(planar(f.odometry.x, f.odometry.y, f.odometry.th));
    if (f.has_experience && f.experience < r.nodes.size()) {
      const Experience& e = r.nodes[f.experience];
      tm.stamps.push_back(f.time);
      tm.poses.push_back(planar(e.x, e.y, e.th));
    }
  }
  eval::write_tum(out / "map_trajectory.tum", tm);
  eval::write_kitti(out / "map_trajectory.kitti", tm);
  eval::write_tum(out / "odometry_trajectory.tum", to);
  eval::write_kitti(out / "odometry_trajectory.kitti", to);

  // Top view: map and odometry aligned onto the ground truth when there is one.
  Errors e = compute_errors(r);
  json p;
  p["title"] = fmt::format("RatSLAM {} ({}): {} experiences, {} links, {} loop closures", config_.name,
                           config_.behaviour.compat ? "openratslam" : "fixed", r.nodes.size(), r.links.size(),
                           r.last_state.loop_closures);
  auto pts = [](const std::vector<Eigen::Vector2d>& v) {
    json a = json::array();
    for (const auto& q : v) a.push_back({q.x(), q.y()});
    return a;
  };
  std::vector<Eigen::Vector2d> nodes, odo, gt;
  for (const Experience& x : r.nodes) nodes.push_back(e.valid ? e.map_fit.apply({x.x, x.y}) : Eigen::Vector2d(x.x, x.y));
  for (const FrameRecord& f : r.frames) {
    odo.push_back(e.valid ? e.odo_fit.apply({f.odometry.x, f.odometry.y}) : Eigen::Vector2d(f.odometry.x, f.odometry.y));
    if (f.truth.valid) gt.emplace_back(f.truth.x, f.truth.y);
  }
  p["nodes"] = pts(nodes);
  p["odometry"] = pts(odo);
  p["ground_truth"] = pts(gt);
  p["links"] = json::array();
  for (const Link& l : r.links) p["links"].push_back({l.from, l.to});
  if (e.valid) {
    p["map_error_m"] = e.map;
    p["odometry_error_m"] = e.odometry;
  }
  run_plot("ratslam_map", p, out / "ratslam_map.png");
}

std::unique_ptr<Algorithm> make_ratslam(const AlgorithmOptions& o, std::shared_ptr<const Dataset> dataset) {
  Config c = load_config(o.preset, o.compat, o.extra);
  return std::make_unique<RatSlamAlgorithm>(std::move(c), std::move(dataset));
}

}  // namespace adequa::ratslam
