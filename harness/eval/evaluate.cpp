#include "harness/eval/evaluate.hpp"

#include <cmath>

#include <fmt/format.h>

#include <filesystem>

#include "harness/data/io.hpp"
#include "harness/util/error.hpp"

namespace adequa::eval {
namespace fs = std::filesystem;

Eigen::Vector3d parse_up(const std::string& s) {
  if (s == "x") return Eigen::Vector3d::UnitX();
  if (s == "y") return Eigen::Vector3d::UnitY();
  if (s == "z") return Eigen::Vector3d::UnitZ();
  if (s == "-x") return -Eigen::Vector3d::UnitX();
  if (s == "-y") return -Eigen::Vector3d::UnitY();
  if (s == "-z") return -Eigen::Vector3d::UnitZ();
  throw InputError("--up", "\"" + s + "\"", "x, y, z, -x, -y or -z");
}

namespace {
json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Top-view coordinates of positions in the plane perpendicular to up.
json top_view(const std::vector<Eigen::Vector3d>& p, const Eigen::Vector3d& up) {
  Eigen::Vector3d u = up.normalized();
  Eigen::Vector3d a = std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d e1 = (a - a.dot(u) * u).normalized(), e2 = u.cross(e1);
  json out = json::array();
  for (const auto& q : p) out.push_back({q.dot(e1), q.dot(e2)});
  return out;
}
}  // namespace

json evaluate(const EvalOptions& opt) {
  if (opt.gt.empty()) throw InputError("--gt", "nothing", "a ground-truth trajectory file or dataset folder");
  if (opt.est.empty() && opt.map_nodes.empty() && opt.loops.empty())
    throw InputError("adequa eval", "no estimate", "--est TRAJECTORY, --map EXPERIENCES.csv or --loops LOOPS.csv");
  Trajectory gt = read_trajectory(opt.gt, opt.gt_format);
  Eigen::Vector3d up = !opt.up.empty() ? parse_up(opt.up) : gt.format == "kitti" ? Eigen::Vector3d(0, -1, 0) : Eigen::Vector3d::UnitZ();
  json out = {{"format", "adequa.eval/1"},
              {"ground_truth", {{"path", opt.gt}, {"format", gt.format}, {"poses", gt.size()}, {"timestamps", gt.has_stamps}}},
              {"up", vec(up)}};
  if (!opt.est.empty()) {
    Trajectory est = read_trajectory(opt.est, opt.est_format);
    if (!opt.est_times.empty()) attach_times(est, read_kitti_times(opt.est_times), opt.est_times);
    Association a = associate(gt, est, opt.max_diff, opt.offset);
    out["estimate"] = {{"path", opt.est}, {"format", est.format}, {"poses", est.size()}, {"timestamps", est.has_stamps}};
    out["association"] = {{"method", a.method}, {"pairs", a.pairs.size()}, {"max_diff_s", a.max_diff}, {"offset_s", opt.offset}};
    AteResult ate = compute_ate(gt, est, a, opt.align, up);
    out["ate"] = {{"alignment", ate.alignment.to_json()}, {"errors_m", ate.stats.to_json()}};
    RpeResult rpe = compute_rpe(gt, est, a, opt.rpe);
    out["rpe"] = {{"delta", rpe.delta},
                  {"unit", std::string(1, rpe.unit)},
                  {"order", "TUM: E = (Q_j^-1 Q_i)^-1 (P_j^-1 P_i)"},
                  {"translation_m", rpe.trans.to_json()},
                  {"rotation_deg", rpe.rot_deg.to_json()}};
    if (opt.kitti) {
      std::vector<Eigen::Isometry3d> g, e;
      for (auto [i, j] : a.pairs) {
        g.push_back(gt.poses[i]);
        e.push_back(est.poses[j]);
      }
      KittiResult k = compute_kitti(g, e);
      json per = json::array();
      for (const auto& l : k.per_length)
        per.push_back({{"length_m", l.length}, {"segments", l.n}, {"t_err_percent", l.t_err_percent}, {"r_err_deg_per_100m", l.r_err_deg_per_100m}});
      json kj = {{"path_length_m", k.path_length}, {"segments", k.segments.size()}, {"per_length", per}};
      if (k.segments.empty()) {
        kj["t_err_percent"] = nullptr;
        kj["r_err_deg_per_100m"] = nullptr;
        kj["note"] = "no segment: the ground-truth path is shorter than 100 m";
      } else {
        kj["t_err_percent"] = k.t_err_percent;
        kj["r_err_deg_per_100m"] = k.r_err_deg_per_100m;
      }
      out["kitti"] = kj;
    }
    out["plot"] = {{"gt", top_view(ate.gt, up)}, {"est", top_view(ate.aligned_est, up)}};
  }
  if (!opt.map_nodes.empty()) {
    auto nodes = read_map_nodes(opt.map_nodes);
    MapErrorResult m = compute_map_error(nodes, gt, opt.map_align, up);
    out["map"] = {{"path", opt.map_nodes}, {"nodes", m.nodes}, {"alignment", m.alignment.to_json()}, {"errors_m", m.stats.to_json()}};
  }
  if (!opt.loops.empty()) {
    std::string meta_path = opt.meta;
    if (meta_path.empty() && fs::is_directory(opt.gt)) meta_path = (fs::path(opt.gt) / "meta.json").string();
    if (meta_path.empty()) throw InputError("--loops", "no meta.json with revisits", "--meta META.json (or --gt a rendered dataset folder)");
    auto revisits = revisits_from_meta(load_json_file(meta_path), meta_path);
    auto det = read_loop_detections(opt.loops);
    LoopResult l = loop_closure_pr(det, revisits, gt, opt.loop_radius);
    out["loops"] = {{"path", opt.loops},        {"meta", meta_path},
                    {"radius_m", l.radius},     {"detections", l.detections},
                    {"true_positives", l.true_positives}, {"false_positives", l.false_positives},
                    {"revisit_frames", l.revisit_frames}, {"recalled", l.recalled},
                    {"precision", l.precision}, {"recall", l.recall}};
  }
  return out;
}

namespace {

// A number of the report, or "n/a" where it is not one (an empty set's mean, 0/0, an alignment
// without enough pairs): inf, -nan and nulls were printed as if they were results (issue 23).
std::string num(const json& v, int precision) {
  if (!v.is_number()) return "n/a";
  const double d = v.get<double>();
  return std::isfinite(d) ? fmt::format("{:.{}f}", d, precision) : "n/a";
}

}  // namespace

std::string format_report(const json& r) {
  std::string s;
  s += fmt::format("ground truth  {} ({}, {} poses)\n", r["ground_truth"]["path"].get<std::string>(), r["ground_truth"]["format"].get<std::string>(),
                   r["ground_truth"]["poses"].get<std::size_t>());
  auto stats = [](const json& e, const char* unit) {
    const std::size_t n = e.value("n", std::size_t(0));
    if (n == 0) return std::string("none: no pairs to measure (n = 0)");
    return fmt::format("rmse {} {u}  mean {}  median {}  std {}  min {}  max {}  (n = {})", num(e["rmse"], 4), num(e["mean"], 4), num(e["median"], 4),
                       num(e["std"], 4), num(e["min"], 4), num(e["max"], 4), n, fmt::arg("u", unit));
  };
  if (r.contains("estimate")) {
    s += fmt::format("estimate      {} ({}, {} poses)\n", r["estimate"]["path"].get<std::string>(), r["estimate"]["format"].get<std::string>(),
                     r["estimate"]["poses"].get<std::size_t>());
    s += fmt::format("associated    {} pairs by {}\n", r["association"]["pairs"].get<std::size_t>(), r["association"]["method"].get<std::string>());
    const json& al = r["ate"]["alignment"];
    s += fmt::format("ATE ({}, scale {})  {}\n", al["mode"].get<std::string>(), num(al["scale"], 4), stats(r["ate"]["errors_m"], "m"));
    s += fmt::format("RPE (delta {} {}, TUM order)\n  translation  {}\n  rotation     {}\n", r["rpe"]["delta"].get<double>(),
                     r["rpe"]["unit"].get<std::string>(), stats(r["rpe"]["translation_m"], "m"), stats(r["rpe"]["rotation_deg"], "deg"));
    if (r.contains("kitti")) {
      const json& k = r["kitti"];
      if (k["t_err_percent"].is_null()) {
        s += fmt::format("KITTI         {} (path {} m)\n", k["note"].get<std::string>(), num(k["path_length_m"], 1));
      } else {
        s += fmt::format("KITTI         t_err {} %  r_err {} deg/100 m  ({} segments, path {} m)\n", num(k["t_err_percent"], 3),
                         num(k["r_err_deg_per_100m"], 4), k["segments"].get<std::size_t>(), num(k["path_length_m"], 1));
        for (const auto& l : k["per_length"])
          s += fmt::format("  {:>5} m  {:4} segments  t_err {} %  r_err {} deg/100 m\n", num(l["length_m"], 0),
                           l["segments"].get<std::size_t>(), num(l["t_err_percent"], 3), num(l["r_err_deg_per_100m"], 4));
      }
    }
  }
  if (r.contains("map")) {
    const json& m = r["map"];
    s += fmt::format("map error ({}, scale {}, {} nodes)  {}\n", m["alignment"]["mode"].get<std::string>(), num(m["alignment"]["scale"], 4),
                     m["nodes"].get<std::size_t>(), stats(m["errors_m"], "m"));
  }
  if (r.contains("loops")) {
    const json& l = r["loops"];
    const std::size_t det = l["detections"].get<std::size_t>(), rev = l["revisit_frames"].get<std::size_t>();
    s += fmt::format("loop closures  precision {} ({} of {} within {} m)  recall {} ({} of {} revisit frames)\n",
                     det ? num(l["precision"], 3) : std::string("n/a (no detections)"), l["true_positives"].get<std::size_t>(), det,
                     l["radius_m"].get<double>(), rev ? num(l["recall"], 3) : std::string("n/a (no revisits)"), l["recalled"].get<std::size_t>(), rev);
  }
  return s;
}

json plot_data(const json& r) {
  json d = {{"title", "trajectory (top view)"}};
  if (r.contains("plot")) {
    d["gt"] = r["plot"]["gt"];
    d["est"] = r["plot"]["est"];
    d["label_est"] = fmt::format("estimate ({} aligned)", r["ate"]["alignment"]["mode"].get<std::string>());
    d["subtitle"] = fmt::format("ATE rmse {:.3f} m", r["ate"]["errors_m"]["rmse"].get<double>());
  }
  return d;
}

}  // namespace adequa::eval
