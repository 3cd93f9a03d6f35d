#include "algorithms/hoofr/records.hpp"

#include <cstring>
#include <stdexcept>

namespace adequa::hoofr {

std::vector<std::byte> pack_image(std::int64_t frame, double ts, const cv::Mat& img) {
  ImageHeader h{frame, ts, img.empty() ? 0 : img.cols, img.empty() ? 0 : img.rows};
  std::vector<std::byte> out(sizeof h + std::size_t(h.width) * std::size_t(h.height));
  std::memcpy(out.data(), &h, sizeof h);
  for (int r = 0; r < h.height; ++r) std::memcpy(out.data() + sizeof h + std::size_t(r) * std::size_t(h.width), img.ptr(r), std::size_t(h.width));
  return out;
}

cv::Mat view_image(std::span<const std::byte> bytes, ImageHeader* header) {
  ImageHeader h;
  if (bytes.size() >= sizeof h) std::memcpy(&h, bytes.data(), sizeof h);
  if (header) *header = h;
  if (h.width <= 0 || h.height <= 0 || bytes.size() < sizeof h + std::size_t(h.width) * std::size_t(h.height)) return {};
  return cv::Mat(h.height, h.width, CV_8UC1, const_cast<std::byte*>(bytes.data() + sizeof h));
}

namespace {
struct KeyFrameHeader {
  std::int32_t id, previous;
  std::int64_t frame;
  double timestamp;
  double pose[12], odometry[12];
  std::uint32_t features, points, width, height;
};
struct PackedPoint {
  std::int32_t feature;
  std::uint32_t octave;
  float camera[3];
  float world[3];
};
}  // namespace

std::size_t keyframe_bytes(std::size_t features, std::size_t points) {
  return sizeof(KeyFrameHeader) + features * (sizeof(Keypoint) + sizeof(Descriptor)) + points * sizeof(PackedPoint);
}

std::vector<std::byte> pack_keyframe(const KeyFrame& kf) {
  KeyFrameHeader h{};
  h.id = kf.id;
  h.previous = kf.previous;
  h.frame = kf.frame;
  h.timestamp = kf.timestamp;
  pose_to_array(kf.pose, h.pose);
  pose_to_array(kf.odometry, h.odometry);
  h.features = std::uint32_t(kf.features.size());
  h.points = std::uint32_t(kf.points.size());
  h.width = std::uint32_t(kf.features.width);
  h.height = std::uint32_t(kf.features.height);
  std::vector<std::byte> out(keyframe_bytes(kf.features.size(), kf.points.size()));
  std::byte* p = out.data();
  std::memcpy(p, &h, sizeof h);
  p += sizeof h;
  std::memcpy(p, kf.features.keypoints.data(), h.features * sizeof(Keypoint));
  p += h.features * sizeof(Keypoint);
  std::memcpy(p, kf.features.descriptors.data(), h.features * sizeof(Descriptor));
  p += h.features * sizeof(Descriptor);
  for (const MapPoint& m : kf.points) {
    // Camera-frame points are exact in float at KITTI depths; world points are recomputed from
    // the pose on unpacking so that double precision survives the port.
    PackedPoint pp{m.feature, m.octave, {float(m.camera.x()), float(m.camera.y()), float(m.camera.z())},
                   {float(m.world.x()), float(m.world.y()), float(m.world.z())}};
    std::memcpy(p, &pp, sizeof pp);
    p += sizeof pp;
  }
  return out;
}

KeyFrame unpack_keyframe(std::span<const std::byte> bytes) {
  KeyFrameHeader h;
  if (bytes.size() < sizeof h) throw std::logic_error("keyframe record shorter than its header");
  std::memcpy(&h, bytes.data(), sizeof h);
  if (bytes.size() < keyframe_bytes(h.features, h.points)) throw std::logic_error("keyframe record shorter than declared");
  KeyFrame kf;
  kf.id = h.id;
  kf.previous = h.previous;
  kf.frame = h.frame;
  kf.timestamp = h.timestamp;
  kf.pose = pose_from_array(h.pose);
  kf.odometry = pose_from_array(h.odometry);
  kf.features.width = int(h.width);
  kf.features.height = int(h.height);
  kf.features.keypoints.resize(h.features);
  kf.features.descriptors.resize(h.features);
  const std::byte* p = bytes.data() + sizeof h;
  std::memcpy(kf.features.keypoints.data(), p, h.features * sizeof(Keypoint));
  p += h.features * sizeof(Keypoint);
  std::memcpy(kf.features.descriptors.data(), p, h.features * sizeof(Descriptor));
  p += h.features * sizeof(Descriptor);
  kf.points.resize(h.points);
  for (MapPoint& m : kf.points) {
    PackedPoint pp;
    std::memcpy(&pp, p, sizeof pp);
    p += sizeof pp;
    m.feature = pp.feature;
    m.octave = std::uint8_t(pp.octave);
    m.camera = Eigen::Vector3d(pp.camera[0], pp.camera[1], pp.camera[2]);
    m.world = kf.pose * m.camera;
    m.descriptor = kf.features.descriptors[std::size_t(pp.feature)];
  }
  return kf;
}

FramePose frame_pose(const FrameResult& r) {
  FramePose fp;
  fp.frame = r.frame;
  fp.reference = r.reference;
  fp.state = std::uint8_t(r.state);
  fp.new_keyframe = r.new_keyframe;
  fp.matches = r.matches;
  fp.inliers = r.inliers;
  fp.stereo_points = r.stereo_points;
  pose_to_array(r.pose, fp.pose);
  pose_to_array(r.relative, fp.relative);
  return fp;
}

}  // namespace adequa::hoofr
