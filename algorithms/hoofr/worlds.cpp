#include "algorithms/hoofr/worlds.hpp"

#include <chrono>
#include <cmath>
#include <fstream>

#include <unistd.h>

#include <fmt/format.h>

#include "algorithms/hoofr/driver.hpp"
#include "harness/data/dataset.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::hoofr {

namespace fs = std::filesystem;

synthworld::SynthOptions WorldSpec::synth_options() const {
  synthworld::SynthOptions so;
  so.kind = synthworld::RigKind::Stereo;
  so.route = route;
  so.laps = laps;
  so.frames = frames;
  so.speed = speed;
  so.lighting = lighting;
  so.sensor_noise = sensor_noise;
  so.seed = seed;
  so.progress = false;
  so.force = true;
  return so;
}

json WorldSpec::to_json() const {
  return {{"name", name},   {"route", synthworld::to_string(route)}, {"laps", laps},
          {"frames", frames}, {"speed", speed}, {"lighting", lighting}, {"sensor_noise", sensor_noise}, {"seed", seed}};
}

WorldSpec WorldSpec::from_json(const json& j) {
  WorldSpec s;
  s.name = j.at("name").get<std::string>();
  s.route = synthworld::parse_route_kind(j.at("route").get<std::string>());
  s.laps = j.at("laps").get<int>();
  s.frames = j.at("frames").get<int>();
  s.speed = j.at("speed").get<double>();
  s.lighting = j.at("lighting").get<std::string>();
  s.sensor_noise = j.at("sensor_noise").get<double>();
  s.seed = j.at("seed").get<std::uint64_t>();
  return s;
}

std::vector<WorldSpec> benchmark_worlds(bool quick) {
  using synthworld::RouteKind;
  std::vector<WorldSpec> w;
  auto add = [&](RouteKind r, int laps, int frames, double speed, const char* light, double noise, std::uint64_t seed) {
    WorldSpec s;
    s.route = r;
    s.laps = laps;
    s.frames = frames;
    s.speed = speed;
    s.lighting = light;
    s.sensor_noise = noise;
    s.seed = seed;
    s.name = fmt::format("{}-l{}-f{}-v{:g}-{}-n{:g}-s{}", synthworld::to_string(r), laps, frames, speed, light, noise, seed);
    w.push_back(s);
  };
  if (quick) {
    // CI: 4 short worlds, both routes, one of each with a revisit. A revisit needs a lap longer
    // than loop detection's 20 s exclusion window (hoofr.md §3.6): 2 laps take 440 frames.
    add(RouteKind::Block, 1, 300, 8, "none", 1, 101);
    add(RouteKind::Block, 2, 440, 10, "laps", 2, 102);
    add(RouteKind::FigureEight, 1, 300, 8, "none", 1, 103);
    add(RouteKind::FigureEight, 2, 440, 12, "laps", 0, 104);
    return w;
  }
  // The full list: 24 worlds, 12 per route, 1-3 laps, 400-2000 frames, 5-12 m/s, lighting
  // changing between laps or not, sensor noise 0-3 grey levels, a seed of its own each (a city
  // of its own). The reported failures are among them: the block at 8 m/s (seeds 7 and
  // 11 here, the user's own seed unknown), the 2-lap world of seed 5 (755 frames) and the
  // reproduction's street (scenarios/reproduce.json: one lap, seed 2, 10 + 1000 frames).
  add(RouteKind::Block, 1, 500, 8, "laps", 1, 7);
  add(RouteKind::Block, 1, 500, 8, "laps", 1, 11);
  add(RouteKind::Block, 2, 755, 8, "laps", 1, 5);
  add(RouteKind::Block, 1, 1010, 8, "laps", 1, 2);
  add(RouteKind::Block, 1, 400, 5, "none", 0, 21);
  add(RouteKind::Block, 1, 400, 12, "none", 3, 22);
  add(RouteKind::Block, 2, 800, 10, "laps", 2, 23);
  add(RouteKind::Block, 3, 1200, 9, "laps", 0, 25);
  add(RouteKind::Block, 3, 2000, 7, "laps", 3, 26);
  add(RouteKind::Block, 2, 600, 12, "laps", 1, 27);
  add(RouteKind::Block, 1, 600, 11, "none", 2, 28);
  add(RouteKind::Block, 2, 900, 6, "none", 1, 24);
  add(RouteKind::FigureEight, 1, 500, 8, "laps", 1, 31);
  add(RouteKind::FigureEight, 1, 400, 5, "none", 0, 32);
  add(RouteKind::FigureEight, 1, 600, 12, "laps", 3, 33);
  add(RouteKind::FigureEight, 2, 800, 8, "laps", 1, 34);
  add(RouteKind::FigureEight, 2, 1000, 6, "none", 2, 35);
  add(RouteKind::FigureEight, 2, 800, 11, "laps", 0, 36);
  add(RouteKind::FigureEight, 3, 1200, 9, "laps", 1, 37);
  add(RouteKind::FigureEight, 3, 1500, 10, "none", 3, 38);
  add(RouteKind::FigureEight, 1, 700, 10, "none", 1, 39);
  add(RouteKind::FigureEight, 2, 900, 12, "laps", 2, 40);
  add(RouteKind::FigureEight, 1, 500, 7, "laps", 2, 42);
  add(RouteKind::FigureEight, 1, 400, 9, "none", 1, 43);
  return w;
}

namespace {

double heading(const Eigen::Isometry3d& twc) {
  // Camera z forward, y down: the heading is the angle of the optical axis in the x-z plane.
  return std::atan2(twc.linear()(0, 2), twc.linear()(2, 2));
}

double wrap_deg(double rad) {
  double d = rad * 180.0 / M_PI;
  while (d > 180) d -= 360;
  while (d < -180) d += 360;
  return d;
}

}  // namespace

LoopScore score_loops(const std::vector<std::pair<std::int64_t, std::int64_t>>& qm, const std::vector<Eigen::Isometry3d>& gt,
                      const std::vector<std::int64_t>& revisits, double metres) {
  LoopScore s;
  // Revisit events: maximal runs of consecutive revisit frames.
  std::vector<std::pair<std::int64_t, std::int64_t>> events;
  for (std::int64_t f : revisits) {
    if (!events.empty() && f == events.back().second + 1)
      events.back().second = f;
    else
      events.emplace_back(f, f);
  }
  s.events = int(events.size());
  std::vector<bool> closed(events.size(), false);
  for (const auto& [q, m] : qm) {
    ++s.loops;
    if (q < 0 || m < 0 || q >= std::int64_t(gt.size()) || m >= std::int64_t(gt.size())) {
      ++s.false_loops;
      continue;
    }
    const double d = (gt[std::size_t(q)].translation() - gt[std::size_t(m)].translation()).norm();
    if (d > metres) {
      ++s.false_loops;
      continue;
    }
    ++s.true_loops;
    for (std::size_t e = 0; e < events.size(); ++e)
      if (q >= events[e].first && q <= events[e].second) closed[e] = true;
  }
  for (bool c : closed) s.events_closed += c;
  return s;
}

json WorldResult::to_json() const {
  return {{"world", spec.to_json()},
          {"frames", frames},
          {"raw", raw.to_json()},
          {"corrected", corrected.to_json()},
          {"loops", loops},
          {"loop_list", loop_list},
          {"true_loops", true_loops},
          {"false_loops", false_loops},
          {"revisit_events", revisit_events},
          {"revisit_events_closed", revisit_events_closed},
          {"lost", lost},
          {"relocalised", relocalised},
          {"keyframes", keyframes},
          {"ms_per_frame", ms_per_frame},
          {"render_s", render_s},
          {"passed", failures.empty()},
          {"failures", failures}};
}

namespace {
TrajectoryMetrics metrics_from_json(const json& j) {
  TrajectoryMetrics m;
  m.poses = j.at("poses").get<std::size_t>();
  m.path_length = j.at("path_length_m").get<double>();
  m.ate_rmse = j.at("ate_rmse_m").get<double>();
  m.ate_percent = j.at("ate_percent_of_path").get<double>();
  m.final_error = j.at("final_error_m").get<double>();
  m.translation_percent = j.at("translation_error_percent").get<double>();
  m.kitti_t_err = j.at("kitti_t_err_percent").get<double>();
  m.kitti_r_err = j.at("kitti_r_err_deg_per_100m").get<double>();
  m.kitti_segments = j.at("kitti_segments").get<std::size_t>();
  return m;
}
}  // namespace

WorldResult WorldResult::from_json(const json& j) {
  WorldResult r;
  r.spec = WorldSpec::from_json(j.at("world"));
  r.frames = j.at("frames").get<std::int64_t>();
  r.raw = metrics_from_json(j.at("raw"));
  r.corrected = metrics_from_json(j.at("corrected"));
  r.loops = j.at("loops").get<int>();
  r.loop_list = j.at("loop_list");
  r.true_loops = j.at("true_loops").get<int>();
  r.false_loops = j.at("false_loops").get<int>();
  r.revisit_events = j.at("revisit_events").get<int>();
  r.revisit_events_closed = j.at("revisit_events_closed").get<int>();
  r.lost = j.at("lost").get<int>();
  r.relocalised = j.at("relocalised").get<int>();
  r.keyframes = j.at("keyframes").get<int>();
  r.ms_per_frame = j.at("ms_per_frame").get<double>();
  r.render_s = j.at("render_s").get<double>();
  r.failures = j.at("failures").get<std::vector<std::string>>();
  return r;
}

WorldResult run_world(const WorldSpec& spec, const WorldRunOptions& o) {
  WorldResult r;
  r.spec = spec;
  fs::path dir;
  bool temporary = false;
  if (o.data.empty()) {
    dir = fs::temp_directory_path() / fmt::format("adequa_world_{}_{}", spec.name, ::getpid());
    temporary = true;
  } else {
    dir = o.data / spec.name;
  }
  const fs::path stamp = dir / "world_spec.json";
  json meta;
  const auto t0 = std::chrono::steady_clock::now();
  bool reuse = false;
  if (!temporary && fs::exists(stamp) && fs::exists(dir / "meta.json")) {
    try {
      reuse = load_json_file(stamp) == spec.to_json();
    } catch (const std::exception&) {
      reuse = false;
    }
  }
  if (reuse) {
    meta = load_json_file(dir / "meta.json");
  } else {
    meta = synthworld::generate_dataset(spec.synth_options(), dir);
    if (!temporary) write_file_atomic(stamp, spec.to_json().dump(2) + "\n");
  }
  r.render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<Eigen::Isometry3d> gt, raw, corrected;
  std::vector<FramePose> frames;
  std::vector<std::pair<std::int64_t, std::int64_t>> qm;
  {
    std::shared_ptr<const Dataset> ds = open_dataset(dir.string());
    HoofrSlam alg(o.hoofr, ds);
    DriverOptions d;
    d.kind = o.kind;
    d.threads = o.threads;
    const auto t1 = std::chrono::steady_clock::now();
    run_graph_inline(alg, d);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    frames = alg.log().frames;
    corrected = alg.trajectory();
    for (const FramePose& p : frames) {
      gt.push_back(alg.log().ground_truth.at(p.frame));
      raw.push_back(pose_from_array(p.pose));
      r.lost += p.state == std::uint8_t(TrackState::lost);
      r.relocalised += p.state == std::uint8_t(TrackState::relocalised);
      r.keyframes += p.new_keyframe;
    }
    for (const LoopCandidate& l : alg.log().loops) {
      const std::int64_t q = alg.log().keyframe_frame.at(l.query), m = alg.log().keyframe_frame.at(l.match);
      qm.emplace_back(q, m);
      const Eigen::Isometry3d& gq = alg.log().ground_truth.at(q);
      const Eigen::Isometry3d& gm = alg.log().ground_truth.at(m);
      const Eigen::Isometry3d truth = gm.inverse() * gq, measured = pose_from_array(l.z);
      const Eigen::Isometry3d e = truth.inverse() * measured;
      r.loop_list.push_back({{"query_frame", q}, {"match_frame", m}, {"inliers", l.inliers}, {"matches", l.matches},
                             {"true_distance_m", (gq.translation() - gm.translation()).norm()},
                             {"measured_distance_m", measured.translation().norm()},
                             {"edge_error_m", e.translation().norm()},
                             {"edge_error_deg", Eigen::AngleAxisd(e.linear()).angle() * 180 / M_PI}});
    }
    r.frames = std::int64_t(frames.size());
    r.ms_per_frame = r.frames > 0 ? 1000.0 * wall / double(r.frames) : 0;
  }
  if (temporary) fs::remove_all(dir);

  std::vector<std::int64_t> revisits;
  for (const auto& v : meta.at("revisits"))
    if (v.at("frame").get<std::int64_t>() < r.frames) revisits.push_back(v.at("frame").get<std::int64_t>());
  const LoopScore ls = score_loops(qm, gt, revisits, o.targets.false_loop_metres);
  r.loops = ls.loops;
  r.true_loops = ls.true_loops;
  r.false_loops = ls.false_loops;
  r.revisit_events = ls.events;
  r.revisit_events_closed = ls.events_closed;
  r.raw = evaluate_trajectory(gt, raw);
  r.corrected = evaluate_trajectory(gt, corrected);

  const WorldTargets& t = o.targets;
  if (r.corrected.kitti_t_err > t.max_t_err) r.failures.push_back(fmt::format("t_err {:.2f} % > {:g} %", r.corrected.kitti_t_err, t.max_t_err));
  if (r.corrected.kitti_r_err > t.max_r_err)
    r.failures.push_back(fmt::format("r_err {:.3f} deg/100 m > {:g}", r.corrected.kitti_r_err, t.max_r_err));
  if (r.corrected.ate_percent > t.max_ate_percent)
    r.failures.push_back(fmt::format("ATE {:.3f} % of the path > {:g} %", r.corrected.ate_percent, t.max_ate_percent));
  if (r.false_loops > 0) r.failures.push_back(fmt::format("{} false loop closure(s)", r.false_loops));
  if (spec.laps > 1 && r.revisit_events_closed < r.revisit_events)
    r.failures.push_back(fmt::format("{} of {} revisits without a true closure", r.revisit_events - r.revisit_events_closed, r.revisit_events));

  if (!o.frames_csv.empty()) {
    std::string csv =
        "frame,state,new_keyframe,reference,matches,inliers,stereo_points,raw_x,raw_y,raw_z,raw_heading_deg,"
        "gt_x,gt_y,gt_z,gt_heading_deg,corrected_x,corrected_y,corrected_z,raw_error_m,corrected_error_m,"
        "step_heading_error_deg,step_translation_error_m\n";
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const FramePose& p = frames[i];
      double dh = 0, dt = 0;
      if (i > 0) {
        const Eigen::Isometry3d se = raw[i - 1].inverse() * raw[i], sg = gt[i - 1].inverse() * gt[i];
        dh = wrap_deg(heading(se) - heading(sg));
        dt = (se.translation() - sg.translation()).norm();
      }
      csv += fmt::format("{},{},{},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.3f},{:.4f},{:.4f},{:.4f},{:.3f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},{:.4f}\n",
                         p.frame, int(p.state), int(p.new_keyframe), p.reference, p.matches, p.inliers, p.stereo_points,
                         raw[i].translation().x(), raw[i].translation().y(), raw[i].translation().z(), wrap_deg(heading(raw[i])),
                         gt[i].translation().x(), gt[i].translation().y(), gt[i].translation().z(), wrap_deg(heading(gt[i])),
                         corrected[i].translation().x(), corrected[i].translation().y(), corrected[i].translation().z(),
                         (raw[i].translation() - gt[i].translation()).norm(), (corrected[i].translation() - gt[i].translation()).norm(), dh,
                         dt);
    }
    fs::create_directories(o.frames_csv.parent_path());
    write_file_atomic(o.frames_csv, csv);
  }
  return r;
}

namespace {
struct Column {
  const char* title;
  std::string (*cell)(const WorldResult&);
};
std::string f2(double v) { return v < 0 ? "n/a" : fmt::format("{:.2f}", v); }
std::string f3(double v) { return v < 0 ? "n/a" : fmt::format("{:.3f}", v); }
const std::vector<Column>& columns() {
  static const std::vector<Column> c = {
      {"world", [](const WorldResult& r) { return r.spec.name; }},
      {"frames", [](const WorldResult& r) { return std::to_string(r.frames); }},
      {"path_m", [](const WorldResult& r) { return fmt::format("{:.0f}", r.corrected.path_length); }},
      {"t_err_pct", [](const WorldResult& r) { return f2(r.corrected.kitti_t_err); }},
      {"r_err_deg_per_100m", [](const WorldResult& r) { return f3(r.corrected.kitti_r_err); }},
      {"ate_m", [](const WorldResult& r) { return f3(r.corrected.ate_rmse); }},
      {"ate_pct_path", [](const WorldResult& r) { return f3(r.corrected.ate_percent); }},
      {"raw_t_err_pct", [](const WorldResult& r) { return f2(r.raw.kitti_t_err); }},
      {"loops", [](const WorldResult& r) { return std::to_string(r.loops); }},
      {"true_loops", [](const WorldResult& r) { return std::to_string(r.true_loops); }},
      {"false_loops", [](const WorldResult& r) { return std::to_string(r.false_loops); }},
      {"revisits_missed", [](const WorldResult& r) { return std::to_string(r.revisit_events - r.revisit_events_closed); }},
      {"lost", [](const WorldResult& r) { return std::to_string(r.lost); }},
      {"relocalised", [](const WorldResult& r) { return std::to_string(r.relocalised); }},
      {"keyframes", [](const WorldResult& r) { return std::to_string(r.keyframes); }},
      {"ms_per_frame", [](const WorldResult& r) { return fmt::format("{:.1f}", r.ms_per_frame); }},
      {"passed", [](const WorldResult& r) { return std::string(r.failures.empty() ? "yes" : "NO"); }},
  };
  return c;
}
}  // namespace

std::string worlds_markdown(const std::vector<WorldResult>& rows, const std::string& extractor) {
  std::string md = fmt::format("HOOFR-SLAM ({} extractor) on {} rendered worlds\n\n|", extractor, rows.size());
  for (const Column& c : columns()) md += fmt::format(" {} |", c.title);
  md += "\n|";
  for (std::size_t i = 0; i < columns().size(); ++i) md += i == 0 ? "---|" : "---:|";
  md += "\n";
  int passed = 0;
  double ms = 0, te = 0;
  for (const WorldResult& r : rows) {
    md += "|";
    for (const Column& c : columns()) md += fmt::format(" {} |", c.cell(r));
    md += "\n";
    passed += r.failures.empty();
    ms += r.ms_per_frame * double(r.frames);
    te += double(r.frames);
  }
  md += fmt::format("\n{} of {} worlds meet every target; {:.1f} ms per frame over all frames.\n", passed, rows.size(), te > 0 ? ms / te : 0);
  for (const WorldResult& r : rows)
    for (const std::string& f : r.failures) md += fmt::format("- {}: {}\n", r.spec.name, f);
  return md;
}

std::string worlds_csv(const std::vector<WorldResult>& rows, const std::string& extractor) {
  std::string csv = "extractor";
  for (const Column& c : columns()) csv += std::string(",") + c.title;
  csv += "\n";
  for (const WorldResult& r : rows) {
    csv += extractor;
    for (const Column& c : columns()) csv += "," + c.cell(r);
    csv += "\n";
  }
  return csv;
}

json worlds_json(const std::vector<WorldResult>& rows, const std::string& extractor) {
  json w = json::array();
  int passed = 0;
  for (const WorldResult& r : rows) {
    w.push_back(r.to_json());
    passed += r.failures.empty();
  }
  return {{"format", "adequa.hoofr-worlds/1"}, {"extractor", extractor}, {"worlds", w}, {"passed", passed}, {"total", rows.size()}};
}

}  // namespace adequa::hoofr
