#pragma once
// Renders a World through a level camera: a rectified pinhole camera (one half of a KITTI-like
// stereo rig) or a cylindrical 360° panorama (RatSLAM-style). Because every surface is either the
// ground plane or a vertical wall and the camera is level, each image column is one vertical
// plane of rays: the walls it crosses are found once per column (2-D slab tests), and each pixel
// then only decides ground, wall, roof or sky from its elevation. Pixels are independent, so the
// output does not depend on the number of threads.
#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include <opencv2/core.hpp>

#include "harness/data/synth/world.hpp"

namespace adequa::synthworld {

// Pinhole camera, rows down, columns right; a pixel (u, v) integer at its centre sees the ray
// through ((u − cx)/fx, (v − cy)/fy, 1) in camera coordinates (x right, y down, z forward).
struct PinholeCamera {
  int width = 1241, height = 376;
  double fx = 718.856, fy = 718.856, cx = 607.1928, cy = 185.2157;
};

// Cylindrical panorama: column u (at its centre u + 0.5) looks at azimuth
// yaw + π − 2π(u + 0.5)/width (the middle column looks forward, the left edge backwards over the
// left shoulder); row v sees elevation slope (cy − v)/f with f = width/(2π) (square pixels).
struct CylinderCamera {
  int width = 600, height = 150;
  double f() const;
  double cy() const { return 0.5 * (height - 1); }
};

// A level camera: position (world metres, z up) and heading (optical axis / forward azimuth).
struct CameraPose {
  double x = 0, y = 0, z = 1.65, yaw = 0;
};

struct RenderOptions {
  double gain = 1.0, gamma = 1.0;  // illumination: out = gain · I^gamma (I in [0, 1])
  double noise_sigma = 1.0;        // sensor noise, grey levels (deterministic from noise_seed)
  std::uint64_t noise_seed = 0;
  double max_range = 250;          // metres; farther boxes are not drawn
};

// 8-bit grey image; depth (optional) receives CV_32F camera depth Z (pinhole) or horizontal
// distance (cylinder) of the surface each pixel sees, +inf for sky.
cv::Mat render(const World& w, const PinholeCamera& cam, const CameraPose& pose, const RenderOptions& opt, cv::Mat* depth = nullptr);
cv::Mat render(const World& w, const CylinderCamera& cam, const CameraPose& pose, const RenderOptions& opt, cv::Mat* depth = nullptr);

// Where a world point appears (pixel coordinates, integer = pixel centre); nullopt behind the
// camera.
std::optional<Eigen::Vector2d> project(const PinholeCamera& cam, const CameraPose& pose, const Eigen::Vector3d& p);
Eigen::Vector2d project(const CylinderCamera& cam, const CameraPose& pose, const Eigen::Vector3d& p);

}  // namespace adequa::synthworld
