#pragma once
// HOOFR-SLAM's accuracy over many rendered worlds (issue 16): a list of stereo worlds spanning
// routes, laps, lengths, speeds, lighting, sensor noise and seeds; a run of HOOFR-SLAM on each
// with its accuracy (KITTI segment errors, ATE, loop closures true and false, revisits missed,
// frames lost and relocalised) beside its time per frame; the table (Markdown, CSV, JSON) and the
// per-frame tracking record of each world, so that a failure can be read frame by frame.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "algorithms/hoofr/metrics.hpp"
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/util/json.hpp"

namespace adequa::hoofr {

struct WorldSpec {
  std::string name;  // unique, file-name safe
  synthworld::RouteKind route = synthworld::RouteKind::Block;
  int laps = 1, frames = 400;  // frames 0: the renderer's default lap length
  double speed = 8;
  std::string lighting = "none";
  double sensor_noise = 1;
  std::uint64_t seed = 1;
  synthworld::SynthOptions synth_options() const;
  json to_json() const;
  static WorldSpec from_json(const json& j);
};

// The benchmark's worlds: the full list (at least 24, both routes, 1-3 laps, 400-2000 frames,
// 5-12 m/s, lighting on and off, sensor noise 0-3, several seeds) or the reduced CI list (4 worlds
// of 300-440 frames, both routes). Worlds added later are appended, so earlier names keep their
// meaning.
std::vector<WorldSpec> benchmark_worlds(bool quick);

// The accuracy targets of issue 16, checked per world.
struct WorldTargets {
  double max_t_err = 1.0;        // %
  double max_r_err = 0.5;        // deg / 100 m
  double max_ate_percent = 0.5;  // % of the path
  double false_loop_metres = 5;  // a closure whose frames' true positions are farther apart is false
};

struct WorldResult {
  WorldSpec spec;
  TrajectoryMetrics raw, corrected;  // poses as tracked / final trajectory after loop closure
  int loops = 0, true_loops = 0, false_loops = 0;
  int revisit_events = 0, revisit_events_closed = 0;  // events with a true closure
  int lost = 0, relocalised = 0, keyframes = 0;
  // Every accepted closure: query and match frames, their true distance, the measured relative
  // translation and its error against the ground truth's relative pose.
  json loop_list = json::array();
  std::int64_t frames = 0;
  double ms_per_frame = 0;   // wall time of the whole graph per frame
  double render_s = 0;
  std::vector<std::string> failures;  // targets not met, in words
  json to_json() const;
  static WorldResult from_json(const json& j);  // what to_json wrote (a benchmark's per-world file)
};

struct WorldRunOptions {
  HoofrOptions hoofr;
  std::string kind = "cpu_pool";  // driver's unit kind
  int threads = 2;
  std::filesystem::path data;     // where worlds are rendered (kept and reused when given)
  std::filesystem::path frames_csv;  // per-frame tracking record written here when not empty
  WorldTargets targets;
};

// Renders the world (or reuses data/<name> when its meta.json matches), runs HOOFR-SLAM on it
// and scores the run.
WorldResult run_world(const WorldSpec& spec, const WorldRunOptions& opts);

// Loop closures scored by the ground truth: a closure is true when the query's and the match's
// true positions lie within `metres`; a revisit event (maximal run of consecutive revisit frames)
// is closed when a true closure's query frame lies in it.
struct LoopScore {
  int loops = 0, true_loops = 0, false_loops = 0, events = 0, events_closed = 0;
};
LoopScore score_loops(const std::vector<std::pair<std::int64_t, std::int64_t>>& query_match_frames,
                      const std::vector<Eigen::Isometry3d>& gt, const std::vector<std::int64_t>& revisit_frames,
                      double metres);

// The table: one row per world plus the mean, in Markdown, CSV and JSON.
std::string worlds_markdown(const std::vector<WorldResult>& rows, const std::string& extractor);
std::string worlds_csv(const std::vector<WorldResult>& rows, const std::string& extractor);
json worlds_json(const std::vector<WorldResult>& rows, const std::string& extractor);

}  // namespace adequa::hoofr
