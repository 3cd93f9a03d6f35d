#pragma once
// The concrete Dataset readers behind open_dataset(): KITTI odometry folders, panoramic folders
// (images/ + odometry.csv + groundtruth.csv, the RatSLAM-style format the renderer writes) and a
// video file with an optional odometry CSV. Each one checks the whole layout when opened, so that
// a bad folder fails before the first frame.
#include <filesystem>
#include <memory>
#include <mutex>

#include "harness/data/dataset.hpp"
#include "harness/data/io.hpp"

#include "harness/data/video_source.hpp"

namespace adequa {

// KITTI odometry layout: image_0/NNNNNN.png (left grey), optional image_1/NNNNNN.png (a frame
// whose right image is missing gets an empty Mat), calib.txt (P0, P1), times.txt, and optional
// ground truth from poses.txt in the folder, poses/NN.txt in it, or ../../poses/NN.txt (the
// development kit's layout, NN = the folder's name).
class KittiDataset : public Dataset {
 public:
  explicit KittiDataset(const std::filesystem::path& dir);
  std::string kind() const override { return "kitti"; }
  std::string path() const override { return dir_.string(); }
  std::size_t size() const override { return left_.size(); }
  Frame frame(std::size_t i) const override;
  std::optional<StereoCalibration> calibration() const override { return calib_; }
  bool has_ground_truth() const override { return !poses_.empty(); }
  json meta() const override;
  const std::vector<Pose34>& poses() const { return poses_; }
  const std::vector<double>& times() const { return times_; }
  std::size_t right_count() const;

 private:
  std::filesystem::path dir_, poses_path_;
  std::vector<std::filesystem::path> left_, right_;  // right_[i] empty when missing
  std::vector<double> times_;
  std::vector<Pose34> poses_;
  StereoCalibration calib_;
  bool times_from_file_ = true;
  json meta_;
  mutable std::mutex mu_;
  mutable cv::Size size_{0, 0};
};

struct PlanarPoseRow {
  double x = 0, y = 0, yaw = 0;
};

// Panoramic layout: images/NNNNNN.png (from 000000), odometry.csv (frame,time,v,omega),
// optional groundtruth.csv (frame,time,x,y,yaw), optional meta.json.
class PanoramicDataset : public Dataset {
 public:
  explicit PanoramicDataset(const std::filesystem::path& dir);
  std::string kind() const override { return "panoramic"; }
  std::string path() const override { return dir_.string(); }
  std::size_t size() const override { return images_.size(); }
  Frame frame(std::size_t i) const override;
  bool has_ground_truth() const override { return !gt_.empty(); }
  bool has_odometry() const override { return !odo_.empty(); }
  json meta() const override { return meta_; }
  const std::vector<PlanarPoseRow>& ground_truth() const { return gt_; }
  const std::vector<Odometry>& odometry() const { return odo_; }
  const std::vector<double>& times() const { return times_; }

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> images_;
  std::vector<double> times_;
  std::vector<Odometry> odo_;
  std::vector<PlanarPoseRow> gt_;
  json meta_;
  mutable std::mutex mu_;
  mutable cv::Size size_{0, 0};
};

// A video file (anything OpenCV's VideoCapture opens) with, beside it, an optional
// `<stem>.odometry.csv` or `odometry.csv` (frame,time,v,omega) and `<stem>.groundtruth.csv` or
// `groundtruth.csv` (frame,time,x,y,yaw). Frames are converted to 8-bit grey. A folder holding
// exactly one video file opens the same way.
class VideoDataset : public Dataset {
 public:
  explicit VideoDataset(const std::filesystem::path& file);
  ~VideoDataset() override;
  std::string kind() const override { return "video"; }
  std::string path() const override { return file_.string(); }
  std::size_t size() const override { return count_; }
  Frame frame(std::size_t i) const override;
  bool has_ground_truth() const override { return !gt_.empty(); }
  bool has_odometry() const override { return !odo_.empty(); }
  json meta() const override { return meta_; }

 private:
  std::filesystem::path file_;
  std::size_t count_ = 0;
  double fps_ = 0;
  std::vector<double> times_;
  std::vector<Odometry> odo_;
  std::vector<PlanarPoseRow> gt_;
  json meta_;
  mutable std::mutex mu_;
  mutable std::unique_ptr<VideoSource> cap_;
  mutable std::size_t next_ = 0;  // index the capture will decode next
};

// Reads odometry.csv (frame,time,v,omega): frames must run 0..n-1 in order.
void read_odometry_csv(const std::filesystem::path& path, std::vector<double>& times, std::vector<Odometry>& odo);
// Reads groundtruth.csv (frame,time,x,y,yaw): frames must run 0..n-1 in order.
void read_groundtruth_csv(const std::filesystem::path& path, std::vector<double>& times, std::vector<PlanarPoseRow>& gt);

// True when the file name looks like a video container OpenCV reads.
bool is_video_file(const std::filesystem::path& p);

}  // namespace adequa
