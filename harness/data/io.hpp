#pragma once
// Low-level readers shared by the dataset formats: numeric text tables with line numbers in their
// errors, CSV with a required header, KITTI calibration / times / pose files, grey image loading.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "harness/data/dataset.hpp"

namespace adequa {

using Pose34 = Eigen::Matrix<double, 3, 4>;

// A CSV file with a header line; every data row must have one number per header column.
struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::vector<int> line;  // 1-based source line of each row (for messages)
  int column(const std::string& name) const;  // -1 when absent
};

// Reads a CSV whose header holds at least the columns `required` (in any order, extra columns are
// kept); InputError naming the file and line on a missing column, a short row or a non-number.
CsvTable read_csv(const std::filesystem::path& path, const std::vector<std::string>& required);

// KITTI calib.txt: lines "Pn: 12 numbers"; P0 and P1 required. InputError naming the line.
StereoCalibration read_kitti_calibration(const std::filesystem::path& path);
// Writes P0..P3 (P2 = P0, P3 = P1 as the rendered rigs have two cameras) in KITTI's format.
std::string format_kitti_calibration(const StereoCalibration& calib);
StereoCalibration make_stereo_calibration(double fx, double fy, double cx, double cy, double baseline);

// times.txt: one number per line (seconds).
std::vector<double> read_kitti_times(const std::filesystem::path& path);
// KITTI poses: one 3x4 row-major matrix (12 numbers) per line.
std::vector<Pose34> read_kitti_poses(const std::filesystem::path& path);
std::string format_kitti_pose(const Pose34& p);

// Image size limits, checked from the header before decoding (issue 23: a PNG claiming 60000x60000
// reached an OpenCV assertion).
inline constexpr std::uint64_t kMaxImageSide = 32768;
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t(1) << 28;  // 16384 x 16384
// InputError naming the file when a PNG, JPEG or PNM header gives a size of 0 or beyond the limits
// (other formats are left to the decoder).
void check_image_header(const std::filesystem::path& path);
// cv::imread after check_image_header, OpenCV's exceptions turned into InputError naming the file
// (an empty Mat for a file OpenCV cannot read, as imread returns).
cv::Mat read_image_checked(const std::filesystem::path& path, int flags);

// 8-bit grey image; InputError naming the file when missing or unreadable. Colour files are
// converted to grey.
cv::Mat load_grey_image(const std::filesystem::path& path);
// PNG bytes of an 8-bit image (for write_file_atomic).
std::string encode_png(const cv::Mat& image);

// Planar pose (x, y, yaw) embedded as a 3x4 camera-to-world matrix with z = 0 (dataset.hpp).
Pose34 planar_pose(double x, double y, double yaw);

}  // namespace adequa
