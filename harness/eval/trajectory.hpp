#pragma once
// Trajectories as the metrics read them: timestamped camera-to-world poses, read and written in
// the KITTI (3x4 row-major per line) and TUM (`t tx ty tz qx qy qz qw`) text formats, or taken
// from a dataset's ground truth (poses.txt + times.txt, groundtruth.csv).
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "harness/data/dataset.hpp"

namespace adequa::eval {

struct Trajectory {
  std::vector<double> stamps;            // seconds (or the frame index when has_stamps is false)
  std::vector<Eigen::Isometry3d> poses;  // camera (body) to world
  bool has_stamps = false;               // false for a bare KITTI file: match by index
  std::string source;                    // file it was read from, for messages
  std::string format;                    // "kitti", "tum", "planar"
  std::size_t size() const { return poses.size(); }
  std::vector<Eigen::Vector3d> positions() const;
};

enum class TrajectoryFormat { Auto, Kitti, Tum, Planar };
TrajectoryFormat parse_trajectory_format(const std::string& s);  // auto|kitti|tum|planar

// Reads a trajectory file. Auto decides from the content: 12 numbers a line is KITTI, 8 is TUM,
// a CSV header frame,time,x,y,yaw is planar (groundtruth.csv). A path that is a dataset folder
// gives that dataset's ground truth with its timestamps. InputError naming the line on a
// malformed row, an empty file, or a mix of line lengths.
Trajectory read_trajectory(const std::filesystem::path& path, TrajectoryFormat format = TrajectoryFormat::Auto);

// Attaches timestamps (e.g. a KITTI times.txt) to an index-matched trajectory.
void attach_times(Trajectory& t, const std::vector<double>& times, const std::string& times_source);

// Ground truth of an opened dataset (InputError when it has none).
Trajectory ground_truth_of(const Dataset& ds);

std::string format_kitti(const Trajectory& t);
std::string format_tum(const Trajectory& t);
// Atomic writes (no partial file).
void write_kitti(const std::filesystem::path& path, const Trajectory& t);
void write_tum(const std::filesystem::path& path, const Trajectory& t);

Eigen::Isometry3d to_isometry(const Eigen::Matrix<double, 3, 4>& P);
Eigen::Matrix<double, 3, 4> to_pose34(const Eigen::Isometry3d& T);

}  // namespace adequa::eval
