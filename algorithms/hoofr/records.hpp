#pragma once
// Flat port records of the HOOFR-SLAM graph (hoofr.md §3.3): images, per-frame poses, keyframes,
// loops and corrections, each a trivially copyable header plus arrays, so that any unit (and
// later an OpenCL device) can hold them.
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "algorithms/hoofr/loop.hpp"
#include "algorithms/hoofr/tracker.hpp"

namespace adequa::hoofr {

struct ImageHeader {
  std::int64_t frame = 0;
  double timestamp = 0;
  std::int32_t width = 0, height = 0;  // 0 x 0: no image this frame (no right camera)
};
std::vector<std::byte> pack_image(std::int64_t frame, double ts, const cv::Mat& img);
// A cv::Mat header over the bytes (no copy); empty when the record holds no image.
cv::Mat view_image(std::span<const std::byte> bytes, ImageHeader* header = nullptr);

struct FramePose {
  std::int64_t frame = 0;
  std::int32_t reference = -1;
  std::uint8_t state = 0, new_keyframe = 0;
  std::uint16_t reserved = 0;
  std::int32_t matches = 0, inliers = 0, stereo_points = 0, reserved2 = 0;
  double pose[12] = {};      // T_wc
  double relative[12] = {};  // T_ref^-1 T_wc
};
static_assert(sizeof(FramePose) == 224);
// The record of a tracked frame (what Mapping sends on its "pose" port, on every unit).
FramePose frame_pose(const FrameResult& r);

struct CorrectedPose {
  std::int32_t id = 0, reserved = 0;
  double pose[12] = {};
};

std::vector<std::byte> pack_keyframe(const KeyFrame& kf);
KeyFrame unpack_keyframe(std::span<const std::byte> bytes);
// Nominal bytes of a keyframe record with n features and n points.
std::size_t keyframe_bytes(std::size_t features, std::size_t points);

}  // namespace adequa::hoofr
