#pragma once
// Mapping (hoofr.md §3.5): stereo matching and triangulation, tracking against the last
// keyframes' points (constant-velocity prediction, grid-restricted projection search, EPnP
// inside RANSAC, then Levenberg–Marquardt refinement), the deterministic keyframe decision, and
// the keyframe store that loop corrections rewrite. A frame without a right image is tracked
// monocularly against the map.
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "algorithms/hoofr/features.hpp"
#include "algorithms/hoofr/matching.hpp"

namespace adequa {
class ThreadPool;
}

namespace adequa::hoofr {

struct Camera {
  double fx = 0, fy = 0, cx = 0, cy = 0, baseline = 0;
  // Disparity of a point at infinity: cx of P0 minus cx of P1. Rectified pairs whose principal
  // points differ (P1 with its own cx) see every point shifted by it; 0 for KITTI odometry.
  double d_inf = 0;
  double bf() const { return fx * baseline; }
};

// 3-D point from a stereo match (hoofr.md §3.5 step 1): z = bf/(d - d_inf), X = (x - cx) z/fx,
// Y = (y - cy) z/fy.
Eigen::Vector3d triangulate(const Camera& cam, double x, double y, double disparity);

struct MapPoint {
  Eigen::Vector3d world = Eigen::Vector3d::Zero();   // world coordinates
  Eigen::Vector3d camera = Eigen::Vector3d::Zero();  // in its keyframe's camera frame (for loop verification)
  Descriptor descriptor;
  std::uint8_t octave = 0;
  int feature = -1;       // index into the keyframe's features
};

struct KeyFrame {
  int id = 0;
  std::int64_t frame = 0;
  double timestamp = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // T_wc, camera to world
  FeatureSet features;   // left features
  std::vector<MapPoint> points;
  int previous = -1;     // odometry edge from this keyframe ...
  Eigen::Isometry3d odometry = Eigen::Isometry3d::Identity();  // ... T_prev^-1 T_this as measured
};

struct TrackerOptions {
  StereoOptions stereo;
  MatchOptions match;
  int local_keyframes = 3;     // local map: points of the last keyframes
  int grid_cell = 40;          // projection search cells (3x3 around the projection)
  double reprojection_px = 2.0;
  double confidence = 0.99;
  int ransac_iterations = 200;
  int min_inliers = 15;         // PnP-RANSAC's floor (loop verification raises it)
  // Tracking (issue 16): a pose is accepted only with at least min_tracked inliers that are at
  // least min_inlier_ratio of the matches PnP saw; a frame whose first search keeps fewer than
  // weak_fraction of the previous frame's inliers is searched again with cells of
  // wide_cell_factor x grid_cell around the prediction, then once more around that pose.
  int min_tracked = 30;
  double min_inlier_ratio = 0.25;
  double weak_fraction = 0.5;
  int wide_cell_factor = 3;
  int min_relocalised = 50;     // brute-force relocalisation needs more (ORB-SLAM2 asks 50)
  double keyframe_rotation_deg = 10;  // a keyframe when the view turned this far from the reference
  int keyframe_interval = 10;  // frames (1 s at 10 Hz)
  double keyframe_ratio = 0.75;
  double max_depth_baselines = 0;  // 0: keep all points; ThDepth = 40 marks far points
};

enum class TrackState : std::uint8_t { initialising = 0, tracking = 1, lost = 2, relocalised = 3 };

struct FrameResult {
  std::int64_t frame = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // T_wc
  int reference = -1;  // reference keyframe id
  Eigen::Isometry3d relative = Eigen::Isometry3d::Identity();  // T_ref^-1 T_wc
  TrackState state = TrackState::initialising;
  int matches = 0, inliers = 0, stereo_points = 0;
  bool new_keyframe = false;
};

// The Mapping block's three searches over one frame's features: stereo matching (§3.5 step 1),
// the grid-restricted projection search (step 2) and brute-force relocalisation. The tracker
// calls them through this interface so that another unit (the opencl Mapping block, whose
// features stay on the device) runs them while the tracking logic stays this one.
class TrackerSearches {
 public:
  virtual ~TrackerSearches() = default;
  // Stereo matches between the frame's left and right features.
  virtual std::vector<StereoMatch> stereo() = 0;
  // Each query descriptor against the left features near its predicted position (ratio test):
  // the 3x3 cells of `cell` pixels around it.
  virtual std::vector<Match> grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions, int cell) = 0;
  // Each query descriptor against every left feature.
  virtual std::vector<Match> bruteforce(const std::vector<Descriptor>& query) = 0;
};

class Tracker {
 public:
  Tracker(Camera cam, TrackerOptions opts) : cam_(cam), opts_(opts) {}
  // One frame. right may be empty (monocular); images are used for sub-pixel stereo refinement.
  FrameResult track(std::int64_t frame, double timestamp, const FeatureSet& left, const FeatureSet* right,
                    const cv::Mat& left_img, const cv::Mat& right_img, ThreadPool* pool = nullptr);
  // The same with the searches done by `searches` (stereo: the frame has right features).
  FrameResult track(std::int64_t frame, double timestamp, const FeatureSet& left, bool stereo, TrackerSearches& searches);
  // Loop correction from Map processing: new T_wc per keyframe id. Map points move with their
  // keyframe (X' = T'_wk T_wk^-1 X) and the current motion state follows the reference keyframe.
  void apply_correction(const std::map<int, Eigen::Isometry3d>& poses);

  const std::vector<KeyFrame>& keyframes() const { return keyframes_; }
  const Camera& camera() const { return cam_; }
  const TrackerOptions& options() const { return opts_; }
  // Stereo points of a pair in the left camera frame (features index, point).
  std::vector<MapPoint> stereo_points(const FeatureSet& left, const FeatureSet& right, const cv::Mat& li,
                                      const cv::Mat& ri, ThreadPool* pool) const;
  // The map points of stereo matches of the left features.
  std::vector<MapPoint> stereo_points(const FeatureSet& left, const std::vector<StereoMatch>& matches) const;

 private:
  void add_keyframe(std::int64_t frame, double ts, const Eigen::Isometry3d& pose, const FeatureSet& left, std::vector<MapPoint> pts);

  Camera cam_;
  TrackerOptions opts_;
  std::vector<KeyFrame> keyframes_;
  Eigen::Isometry3d last_ = Eigen::Isometry3d::Identity(), velocity_ = Eigen::Isometry3d::Identity();
  bool has_last_ = false;
  std::int64_t last_keyframe_frame_ = 0;
  int reference_tracked_ = -1;  // inliers of the first frame tracked after the newest keyframe
  int last_inliers_ = 0;        // inliers of the previous tracked frame
};

// Pose (T_wc) from OpenCV's rvec/tvec (world to camera) and back.
Eigen::Isometry3d pose_from_cv(const cv::Mat& rvec, const cv::Mat& tvec);
void pose_to_cv(const Eigen::Isometry3d& twc, cv::Mat& rvec, cv::Mat& tvec);

// PnP over 3-D points (any frame A) and 2-D keypoints of a camera: T_A,camera; nullopt-like ok
// flag when fewer than min_inliers. Shared by tracking and loop verification.
struct PnpOutcome {
  bool ok = false;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  int inliers = 0;
};
PnpOutcome pnp_ransac(const Camera& cam, const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& img,
                      const TrackerOptions& opts);

}  // namespace adequa::hoofr
