#include "harness/eval/metrics.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "harness/data/io.hpp"
#include "harness/data/synth/world.hpp"
#include "harness/util/error.hpp"

namespace adequa::eval {

namespace {
constexpr double kPi = 3.14159265358979323846;

double rotation_angle(const Eigen::Matrix3d& R) {
  return std::acos(std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0));
}

// Orthonormal basis (e1, e2) of the plane perpendicular to up.
std::pair<Eigen::Vector3d, Eigen::Vector3d> plane_basis(const Eigen::Vector3d& up) {
  Eigen::Vector3d u = up.normalized();
  Eigen::Vector3d a = std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d e1 = (a - a.dot(u) * u).normalized();
  Eigen::Vector3d e2 = u.cross(e1);
  return {e1, e2};
}

bool planar(AlignMode m) { return m == AlignMode::SE2 || m == AlignMode::Sim2; }
}  // namespace

AlignMode parse_align_mode(const std::string& s) {
  if (s == "none") return AlignMode::None;
  if (s == "se3") return AlignMode::SE3;
  if (s == "sim3") return AlignMode::Sim3;
  if (s == "2d" || s == "se2") return AlignMode::SE2;
  if (s == "2d-sim" || s == "sim2") return AlignMode::Sim2;
  throw InputError("--align", "\"" + s + "\"", "none, se3, sim3, 2d or 2d-sim");
}

std::string to_string(AlignMode m) {
  switch (m) {
    case AlignMode::None: return "none";
    case AlignMode::SE3: return "se3";
    case AlignMode::Sim3: return "sim3";
    case AlignMode::SE2: return "2d";
    case AlignMode::Sim2: return "2d-sim";
  }
  return "?";
}

json Alignment::to_json() const {
  json r = json::array();
  for (int i = 0; i < 3; ++i) r.push_back({R(i, 0), R(i, 1), R(i, 2)});
  return {{"mode", eval::to_string(mode)}, {"rotation", r}, {"translation", {t.x(), t.y(), t.z()}}, {"scale", s}};
}

json ErrorStats::to_json() const {
  return {{"n", n}, {"rmse", rmse}, {"mean", mean}, {"median", median}, {"std", std}, {"min", min}, {"max", max}};
}

ErrorStats error_stats(const std::vector<double>& e) {
  ErrorStats s;
  s.n = e.size();
  if (e.empty()) return s;
  double sum = 0, sq = 0;
  for (double x : e) {
    sum += x;
    sq += x * x;
  }
  s.mean = sum / e.size();
  s.rmse = std::sqrt(sq / e.size());
  // Population standard deviation, as numpy.std in TUM's scripts.
  double var = 0;
  for (double x : e) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / e.size());
  std::vector<double> v = e;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  return s;
}

Association associate(const Trajectory& gt, const Trajectory& est, double max_diff, double offset) {
  Association a;
  if (gt.has_stamps && est.has_stamps) {
    a.method = "timestamp";
    a.max_diff = max_diff;
    // All candidate pairs within max_diff, accepted greedily by |Δt| (evaluate_ate.py).
    std::vector<std::tuple<double, std::size_t, std::size_t>> cand;
    for (std::size_t j = 0; j < est.size(); ++j) {
      double t = est.stamps[j] + offset;
      auto lo = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), t - max_diff);
      for (auto it = lo; it != gt.stamps.end() && *it < t + max_diff; ++it) {
        double d = std::abs(*it - t);
        if (d < max_diff) cand.emplace_back(d, static_cast<std::size_t>(it - gt.stamps.begin()), j);
      }
    }
    std::sort(cand.begin(), cand.end());
    std::vector<char> used_g(gt.size(), 0), used_e(est.size(), 0);
    for (auto& [d, i, j] : cand) {
      if (used_g[i] || used_e[j]) continue;
      used_g[i] = used_e[j] = 1;
      a.pairs.emplace_back(i, j);
    }
    std::sort(a.pairs.begin(), a.pairs.end(), [](auto& x, auto& y) { return x.second < y.second; });
    if (a.pairs.empty())
      throw InputError(est.source, fmt::format("no timestamp within {} s of the ground truth's ({} .. {} s against {} .. {} s)", max_diff,
                                               est.stamps.front(), est.stamps.back(), gt.stamps.front(), gt.stamps.back()),
                       "overlapping timestamps (or --offset / --max-diff)");
    return a;
  }
  a.method = "index";
  if (gt.size() != est.size())
    throw InputError(est.source, fmt::format("{} poses", est.size()),
                     fmt::format("as many poses as the ground truth {} ({}), since they are matched by index", gt.source, gt.size()));
  for (std::size_t i = 0; i < gt.size(); ++i) a.pairs.emplace_back(i, i);
  return a;
}

Alignment align_points(const std::vector<Eigen::Vector3d>& model, const std::vector<Eigen::Vector3d>& data, AlignMode mode,
                       const Eigen::Vector3d& up) {
  Alignment al;
  al.mode = mode;
  if (mode == AlignMode::None) return al;
  const std::size_t n = model.size();
  if (n != data.size()) throw std::logic_error("align_points: sizes differ");
  if (n < (planar(mode) ? 2u : 3u))
    throw InputError("alignment", fmt::format("{} associated poses", n), planar(mode) ? "at least 2" : "at least 3");
  if (planar(mode)) {
    auto [e1, e2] = plane_basis(up);
    Eigen::Vector3d u = up.normalized();
    std::vector<Eigen::Vector2d> m(n), d(n);
    Eigen::Vector2d mm = Eigen::Vector2d::Zero(), dm = Eigen::Vector2d::Zero();
    double mu = 0, du = 0;
    for (std::size_t i = 0; i < n; ++i) {
      m[i] = {model[i].dot(e1), model[i].dot(e2)};
      d[i] = {data[i].dot(e1), data[i].dot(e2)};
      mm += m[i];
      dm += d[i];
      mu += model[i].dot(u);
      du += data[i].dot(u);
    }
    mm /= n;
    dm /= n;
    mu /= n;
    du /= n;
    // 2-D Umeyama: the optimal rotation angle is atan2(Σ cross, Σ dot) of centred pairs.
    double sc = 0, sd = 0, var = 0;
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Vector2d a = m[i] - mm, b = d[i] - dm;
      sd += a.dot(b);
      sc += a.x() * b.y() - a.y() * b.x();
      var += a.squaredNorm();
    }
    double th = std::atan2(sc, sd);
    double s = 1;
    if (mode == AlignMode::Sim2) {
      if (var < 1e-18) throw InputError("alignment", "estimated positions that are all the same point", "positions spread in the plane");
      s = std::hypot(sc, sd) / var;
    }
    al.R = Eigen::AngleAxisd(th, u).toRotationMatrix();
    al.s = s;
    // Translation: in-plane from the centroids, along up from the mean heights.
    Eigen::Vector3d mc = mm.x() * e1 + mm.y() * e2 + mu * u, dc = dm.x() * e1 + dm.y() * e2 + du * u;
    al.t = dc - s * (al.R * mc);
    return al;
  }
  Eigen::Vector3d mm = Eigen::Vector3d::Zero(), dm = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mm += model[i];
    dm += data[i];
  }
  mm /= n;
  dm /= n;
  Eigen::Matrix3d W = Eigen::Matrix3d::Zero();
  double var = 0;
  for (std::size_t i = 0; i < n; ++i) {
    W += (model[i] - mm) * (data[i] - dm).transpose();
    var += (model[i] - mm).squaredNorm();
  }
  // hoofr.md §5.2: SVD Wᵀ = U D Vᵀ; S fixes a reflection; R = U S Vᵀ.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(W.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;
  al.R = svd.matrixU() * S * svd.matrixV().transpose();
  if (mode == AlignMode::Sim3) {
    if (var < 1e-18) throw InputError("alignment", "estimated positions that are all the same point", "positions spread in space");
    al.s = (svd.singularValues().asDiagonal() * S).trace() / var;
  }
  al.t = dm - al.s * (al.R * mm);
  return al;
}

AteResult compute_ate(const Trajectory& gt, const Trajectory& est, const Association& a, AlignMode mode, const Eigen::Vector3d& up) {
  AteResult r;
  std::vector<Eigen::Vector3d> m, d;
  for (auto [i, j] : a.pairs) {
    d.push_back(gt.poses[i].translation());
    m.push_back(est.poses[j].translation());
  }
  r.alignment = align_points(m, d, mode, up);
  Eigen::Vector3d u = up.normalized();
  for (std::size_t k = 0; k < m.size(); ++k) {
    Eigen::Vector3d e = r.alignment.apply(m[k]) - d[k];
    if (planar(mode)) e -= e.dot(u) * u;
    r.errors.push_back(e.norm());
    r.aligned_est.push_back(r.alignment.apply(m[k]));
  }
  r.gt = d;
  r.stats = error_stats(r.errors);
  return r;
}

RpeResult compute_rpe(const Trajectory& gt, const Trajectory& est, const Association& a, const RpeOptions& opt) {
  RpeResult r;
  r.delta = opt.delta;
  r.unit = opt.unit;
  if (opt.unit != 'f' && opt.unit != 's' && opt.unit != 'm')
    throw InputError("--rpe-unit", std::string(1, opt.unit), "f (frames), s (seconds) or m (metres)");
  if (!(opt.delta > 0)) throw InputError("--rpe-delta", fmt::format("{}", opt.delta), "a positive delta");
  const std::size_t n = a.pairs.size();
  // The index value of each associated pose (hoofr.md §5.3 step 2).
  std::vector<double> value(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (opt.unit == 'f') value[k] = static_cast<double>(k);
    else if (opt.unit == 's') value[k] = est.stamps[a.pairs[k].second];
    else value[k] = k == 0 ? 0 : value[k - 1] + (est.poses[a.pairs[k].second].translation() - est.poses[a.pairs[k - 1].second].translation()).norm();
  }
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    double target = value[i] + opt.delta;
    auto it = std::lower_bound(value.begin(), value.end(), target);
    std::size_t j;
    if (it == value.end()) j = n - 1;
    else {
      j = static_cast<std::size_t>(it - value.begin());
      if (j > 0 && std::abs(value[j - 1] - target) <= std::abs(value[j] - target)) j = j - 1;
    }
    if (j == n - 1 || j <= i) continue;  // TUM drops pairs whose second index is the last one
    pairs.emplace_back(i, j);
  }
  if (pairs.size() > opt.max_pairs) {
    // Deterministic sample of max_pairs pairs (fixed seed), as evaluate_rpe.py samples randomly.
    synthworld::Rng rng(42);
    for (std::size_t k = 0; k < opt.max_pairs; ++k) {
      std::size_t pick = k + static_cast<std::size_t>(rng.next() % (pairs.size() - k));
      std::swap(pairs[k], pairs[pick]);
    }
    pairs.resize(opt.max_pairs);
    std::sort(pairs.begin(), pairs.end());
  }
  std::vector<double> te, re;
  for (auto [i, j] : pairs) {
    const auto& Pi = gt.poses[a.pairs[i].first];
    const auto& Pj = gt.poses[a.pairs[j].first];
    const auto& Qi = est.poses[a.pairs[i].second];
    const auto& Qj = est.poses[a.pairs[j].second];
    Eigen::Isometry3d E = (Qj.inverse() * Qi).inverse() * (Pj.inverse() * Pi);
    te.push_back(E.translation().norm());
    re.push_back(rotation_angle(E.linear()) * 180.0 / kPi);
  }
  r.trans = error_stats(te);
  r.rot_deg = error_stats(re);
  return r;
}

KittiResult compute_kitti(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& est,
                          const std::vector<double>& lengths, std::size_t step) {
  if (gt.size() != est.size())
    throw InputError("KITTI errors", fmt::format("{} estimated poses", est.size()), fmt::format("{} (one per ground-truth pose)", gt.size()));
  KittiResult r;
  // hoofr.md §5.1 step 1: path distances of the ground truth.
  std::vector<double> dist(gt.size(), 0.0);
  for (std::size_t i = 1; i < gt.size(); ++i) dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  r.path_length = dist.empty() ? 0 : dist.back();
  for (std::size_t f = 0; f < gt.size(); f += step) {
    for (double L : lengths) {
      // Step 3: the first frame more than L metres of path after f.
      auto it = std::upper_bound(dist.begin() + static_cast<std::ptrdiff_t>(f), dist.end(), dist[f] + L);
      if (it == dist.end()) continue;
      std::size_t l = static_cast<std::size_t>(it - dist.begin());
      Eigen::Isometry3d dP = gt[f].inverse() * gt[l], dQ = est[f].inverse() * est[l];
      Eigen::Isometry3d E = dQ.inverse() * dP;
      KittiSegment s;
      s.first_frame = f;
      s.length = L;
      s.r_err = rotation_angle(E.linear()) / L;
      s.t_err = E.translation().norm() / L;
      s.speed = L / (0.1 * static_cast<double>(l - f + 1));
      r.segments.push_back(s);
    }
  }
  double ts = 0, rs = 0;
  for (const auto& s : r.segments) {
    ts += s.t_err;
    rs += s.r_err;
  }
  if (!r.segments.empty()) {
    r.t_err_percent = 100.0 * ts / r.segments.size();
    r.r_err_deg_per_100m = rs / r.segments.size() * (180.0 / kPi) * 100.0;
  }
  for (double L : lengths) {
    double t = 0, rr = 0;
    std::size_t n = 0;
    for (const auto& s : r.segments)
      if (std::abs(s.length - L) < 1.0) {
        t += s.t_err;
        rr += s.r_err;
        ++n;
      }
    if (n > 2) r.per_length.push_back({L, n, 100.0 * t / n, rr / n * (180.0 / kPi) * 100.0});
  }
  return r;
}

std::vector<MapNode> read_map_nodes(const std::filesystem::path& path) {
  CsvTable t = read_csv(path, {"frame", "x", "y"});
  int cf = t.column("frame"), cx = t.column("x"), cy = t.column("y"), cid = t.column("id");
  std::vector<MapNode> out;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    if (row[cf] < 0 || row[cf] != std::floor(row[cf]))
      throw InputError(fmt::format("{}:{}", t.path, t.line[r]), fmt::format("frame {}", row[cf]), "a frame index (integer >= 0)");
    out.push_back({cid >= 0 ? static_cast<long long>(row[cid]) : static_cast<long long>(r), static_cast<std::size_t>(row[cf]), row[cx], row[cy]});
  }
  if (out.empty()) throw InputError(path.string(), "no experiences", "at least one row");
  return out;
}

MapErrorResult compute_map_error(const std::vector<MapNode>& nodes, const Trajectory& gt, AlignMode mode, const Eigen::Vector3d& up) {
  MapErrorResult r;
  std::vector<Eigen::Vector3d> m, d;
  for (const auto& n : nodes) {
    if (n.frame >= gt.size())
      throw InputError(fmt::format("experience {}", n.id), fmt::format("frame {}", n.frame), fmt::format("a frame of the ground truth (0..{})", gt.size() - 1));
    m.emplace_back(n.x, n.y, 0.0);
    d.push_back(gt.poses[n.frame].translation());
  }
  // Node positions are planar (x, y): embed them in the ground truth's plane when it is not z-up.
  if (!up.normalized().isApprox(Eigen::Vector3d::UnitZ())) {
    auto [e1, e2] = plane_basis(up);
    for (auto& p : m) p = p.x() * e1 + p.y() * e2;
  }
  r.alignment = align_points(m, d, mode, up);
  std::vector<double> e;
  Eigen::Vector3d u = up.normalized();
  for (std::size_t k = 0; k < m.size(); ++k) {
    Eigen::Vector3d v = r.alignment.apply(m[k]) - d[k];
    v -= v.dot(u) * u;
    e.push_back(v.norm());
  }
  r.stats = error_stats(e);
  r.nodes = nodes.size();
  return r;
}

std::vector<LoopDetection> read_loop_detections(const std::filesystem::path& path) {
  CsvTable t = read_csv(path, {"frame", "matched_frame"});
  int cf = t.column("frame"), cm = t.column("matched_frame");
  std::vector<LoopDetection> out;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    double f = t.rows[r][cf], g = t.rows[r][cm];
    if (f < 0 || g < 0 || f != std::floor(f) || g != std::floor(g))
      throw InputError(fmt::format("{}:{}", t.path, t.line[r]), fmt::format("frames {}, {}", f, g), "frame indices (integers >= 0)");
    out.push_back({static_cast<std::size_t>(f), static_cast<std::size_t>(g)});
  }
  return out;
}

std::vector<LoopDetection> revisits_from_meta(const json& meta, const std::string& where) {
  JsonView v(meta, where);
  JsonView list = v.at("revisits");
  list.require_array();
  std::vector<LoopDetection> out;
  for (std::size_t i = 0; i < list.size(); ++i) {
    JsonView e = list.at(i);
    long long f = e.at("frame").get_int(), g = e.at("first_visit_frame").get_int();
    if (f < 0 || g < 0) e.fail("non-negative frame indices");
    out.push_back({static_cast<std::size_t>(f), static_cast<std::size_t>(g)});
  }
  return out;
}

LoopResult loop_closure_pr(const std::vector<LoopDetection>& detections, const std::vector<LoopDetection>& revisits, const Trajectory& gt,
                           double radius) {
  LoopResult r;
  r.radius = radius;
  r.detections = detections.size();
  std::vector<char> correct_at(gt.size(), 0);
  for (const auto& d : detections) {
    if (d.frame >= gt.size() || d.matched_frame >= gt.size())
      throw InputError("loop detections", fmt::format("frames {}, {}", d.frame, d.matched_frame), fmt::format("frames of the ground truth (0..{})", gt.size() - 1));
    double dist = (gt.poses[d.frame].translation() - gt.poses[d.matched_frame].translation()).norm();
    if (dist <= radius) {
      ++r.true_positives;
      correct_at[d.frame] = 1;
    } else {
      ++r.false_positives;
    }
  }
  r.revisit_frames = revisits.size();
  for (const auto& v : revisits)
    if (v.frame < gt.size() && correct_at[v.frame]) ++r.recalled;
  r.precision = r.detections ? static_cast<double>(r.true_positives) / r.detections : 0.0;
  r.recall = r.revisit_frames ? static_cast<double>(r.recalled) / r.revisit_frames : 0.0;
  return r;
}

}  // namespace adequa::eval
