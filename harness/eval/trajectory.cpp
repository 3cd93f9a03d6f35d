#include "harness/eval/trajectory.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

#include "harness/data/io.hpp"
#include "harness/data/readers.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::eval {
namespace fs = std::filesystem;

std::vector<Eigen::Vector3d> Trajectory::positions() const {
  std::vector<Eigen::Vector3d> p;
  p.reserve(poses.size());
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

TrajectoryFormat parse_trajectory_format(const std::string& s) {
  if (s == "auto") return TrajectoryFormat::Auto;
  if (s == "kitti") return TrajectoryFormat::Kitti;
  if (s == "tum") return TrajectoryFormat::Tum;
  if (s == "planar") return TrajectoryFormat::Planar;
  throw InputError("--format", "\"" + s + "\"", "auto, kitti, tum or planar");
}

Eigen::Isometry3d to_isometry(const Eigen::Matrix<double, 3, 4>& P) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = P.leftCols<3>();
  T.translation() = P.col(3);
  return T;
}

Eigen::Matrix<double, 3, 4> to_pose34(const Eigen::Isometry3d& T) {
  Eigen::Matrix<double, 3, 4> P;
  P.leftCols<3>() = T.linear();
  P.col(3) = T.translation();
  return P;
}

namespace {

std::vector<std::string> tokens(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

bool number(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(v);
}

Trajectory read_tum(const fs::path& path, const std::string& text) {
  Trajectory t;
  t.source = path.string();
  t.format = "tum";
  t.has_stamps = true;
  std::istringstream in(text);
  std::string line;
  int ln = 0;
  while (std::getline(in, line)) {
    ++ln;
    auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    // evaluate_ate.py also accepts commas as separators.
    for (char& c : line)
      if (c == ',' || c == '\t') c = ' ';
    auto tok = tokens(line);
    if (tok.empty()) continue;
    if (tok.size() != 8)
      throw InputError(fmt::format("{}:{}", path.string(), ln), fmt::format("{} numbers", tok.size()),
                       "8 numbers (TUM: t tx ty tz qx qy qz qw)");
    double v[8];
    for (int k = 0; k < 8; ++k)
      if (!number(tok[k], v[k]))
        throw InputError(fmt::format("{}:{}", path.string(), ln), fmt::format("\"{}\" (field {})", tok[k], k + 1), "a finite number");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (q.norm() < 1e-9)
      throw InputError(fmt::format("{}:{}", path.string(), ln), "a zero quaternion", "a unit quaternion qx qy qz qw");
    q.normalize();
    if (!t.stamps.empty() && !(v[0] > t.stamps.back()))
      throw InputError(fmt::format("{}:{}", path.string(), ln), fmt::format("timestamp {}", v[0]),
                       fmt::format("increasing timestamps (previous {})", t.stamps.back()));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    t.stamps.push_back(v[0]);
    t.poses.push_back(T);
  }
  if (t.poses.empty()) throw InputError(path.string(), "no poses", "at least one TUM pose line");
  return t;
}

Trajectory read_kitti_file(const fs::path& path) {
  Trajectory t;
  t.source = path.string();
  t.format = "kitti";
  auto poses = read_kitti_poses(path);
  if (poses.empty()) throw InputError(path.string(), "no poses", "at least one KITTI pose line (12 numbers)");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    t.poses.push_back(to_isometry(poses[i]));
    t.stamps.push_back(static_cast<double>(i));
  }
  return t;
}

Trajectory read_planar(const fs::path& path) {
  std::vector<double> times;
  std::vector<PlanarPoseRow> gt;
  read_groundtruth_csv(path, times, gt);
  if (gt.empty()) throw InputError(path.string(), "no rows", "at least one pose row");
  Trajectory t;
  t.source = path.string();
  t.format = "planar";
  t.has_stamps = true;
  t.stamps = times;
  for (const auto& g : gt) t.poses.push_back(to_isometry(planar_pose(g.x, g.y, g.yaw)));
  return t;
}

}  // namespace

void attach_times(Trajectory& t, const std::vector<double>& times, const std::string& times_source) {
  if (times.size() != t.poses.size())
    throw InputError(times_source, fmt::format("{} timestamps", times.size()),
                     fmt::format("one per pose of {} ({} poses)", t.source, t.poses.size()));
  t.stamps = times;
  t.has_stamps = true;
}

Trajectory ground_truth_of(const Dataset& ds) {
  if (!ds.has_ground_truth()) throw InputError(ds.path(), "a dataset without ground truth", "poses.txt or groundtruth.csv");
  Trajectory t;
  t.source = ds.path();
  t.has_stamps = true;
  // Reading ground truth must not decode every image: use the readers' tables when known.
  if (auto* k = dynamic_cast<const KittiDataset*>(&ds)) {
    t.format = "kitti";
    for (std::size_t i = 0; i < k->poses().size(); ++i) {
      t.poses.push_back(to_isometry(k->poses()[i]));
      t.stamps.push_back(k->times()[i]);
    }
  } else if (auto* p = dynamic_cast<const PanoramicDataset*>(&ds)) {
    t.format = "planar";
    for (std::size_t i = 0; i < p->ground_truth().size(); ++i) {
      const auto& g = p->ground_truth()[i];
      t.poses.push_back(to_isometry(planar_pose(g.x, g.y, g.yaw)));
      t.stamps.push_back(p->times()[i]);
    }
  } else {
    t.format = "planar";
    for (std::size_t i = 0; i < ds.size(); ++i) {
      Frame f = ds.frame(i);
      if (!f.ground_truth) throw InputError(fmt::format("{}: frame {}", ds.path(), i), "no ground truth", "ground truth for every frame");
      t.poses.push_back(to_isometry(*f.ground_truth));
      t.stamps.push_back(f.timestamp);
    }
  }
  return t;
}

Trajectory read_trajectory(const fs::path& path, TrajectoryFormat format) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return ground_truth_of(*open_dataset(path.string()));
  std::string text = read_text_file(path);
  if (format == TrajectoryFormat::Auto) {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      auto hash = line.find('#');
      if (hash != std::string::npos) line = line.substr(0, hash);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      if (line.find("frame") != std::string::npos && line.find("yaw") != std::string::npos) {
        format = TrajectoryFormat::Planar;
        break;
      }
      for (char& c : line)
        if (c == ',' || c == '\t') c = ' ';
      auto n = tokens(line).size();
      if (n == 12) format = TrajectoryFormat::Kitti;
      else if (n == 8) format = TrajectoryFormat::Tum;
      else
        throw InputError(path.string(), fmt::format("a first pose line of {} fields", n),
                         "a trajectory: 12 numbers a line (KITTI), 8 (TUM) or a groundtruth.csv header");
      break;
    }
    if (format == TrajectoryFormat::Auto) throw InputError(path.string(), "no poses", "a trajectory file (KITTI or TUM)");
  }
  switch (format) {
    case TrajectoryFormat::Kitti: {
      Trajectory t = read_kitti_file(path);
      // A times.txt beside a KITTI pose file gives it timestamps (KITTI sequence folders).
      fs::path times = path.parent_path() / "times.txt";
      if (fs::is_regular_file(times, ec)) {
        auto ts = read_kitti_times(times);
        if (ts.size() == t.size()) attach_times(t, ts, times.string());
      }
      return t;
    }
    case TrajectoryFormat::Tum: return read_tum(path, text);
    case TrajectoryFormat::Planar: return read_planar(path);
    default: break;
  }
  throw std::logic_error("unreachable trajectory format");
}

std::string format_kitti(const Trajectory& t) {
  std::string out;
  for (const auto& T : t.poses) out += format_kitti_pose(to_pose34(T));
  return out;
}

std::string format_tum(const Trajectory& t) {
  std::string out = "# timestamp tx ty tz qx qy qz qw\n";
  for (std::size_t i = 0; i < t.poses.size(); ++i) {
    Eigen::Quaterniond q(t.poses[i].linear());
    q.normalize();
    const auto& p = t.poses[i].translation();
    out += fmt::format("{:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n", t.stamps[i], p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
  }
  return out;
}

void write_kitti(const fs::path& path, const Trajectory& t) { write_file_atomic(path, format_kitti(t)); }
void write_tum(const fs::path& path, const Trajectory& t) { write_file_atomic(path, format_tum(t)); }

}  // namespace adequa::eval
