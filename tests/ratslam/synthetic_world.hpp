#pragma once
// A small procedural panoramic world for the RatSLAM tests (until the datasets renderer is used):
// pillars of different brightness and height scattered around an elliptical loop, seen in
// grey 360° panoramas whose column c looks at bearing heading + π − 2π(c + ½)/W — columns run
// clockwise, the convention of the harness renderer (harness/data/synth/render.hpp) and of
// camera images, which the fixed behaviour's heading sign follows (ratslam.md §2.3; see
// test_rendered.cpp) — with drifting wheel odometry.
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "harness/data/dataset.hpp"

namespace adequa::ratslam::testing {

struct WorldOptions {
  int width = 240, height = 40;
  double a = 14, b = 9;            // ellipse half-axes (m)
  int frames_per_lap = 220;
  double laps = 3.2;
  double dt = 0.1;
  double v_scale_error = 0.03;     // odometry: speed scale error
  double omega_bias = 0.02;        // rad/s added to ω
  double noise = 0.01;             // relative noise on v and ω
  unsigned seed = 7;
  int pillars = 90;
};

class SyntheticLoop final : public Dataset {
 public:
  explicit SyntheticLoop(WorldOptions o = {}) : o_(o) {
    std::mt19937 rng(o.seed);
    std::uniform_real_distribution<double> u(0, 1);
    const double pi = std::numbers::pi;
    // Pillars in a band around the route (inside and outside the ellipse).
    for (int i = 0; i < o.pillars; ++i) {
      const double s = 2 * pi * u(rng);
      const double off = (u(rng) < 0.5 ? -1 : 1) * (1.5 + 6 * u(rng));
      const double x = (o.a + off) * std::cos(s), y = (o.b + off) * std::sin(s);
      pillars_.push_back({x, y, 0.2 + 0.4 * u(rng), 30 + 200 * u(rng), 0.8 + 2.5 * u(rng)});
    }
    const int n = int(o.frames_per_lap * o.laps);
    std::normal_distribution<double> g(0, 1);
    double prev_x = 0, prev_y = 0, prev_th = 0;
    for (int f = 0; f < n; ++f) {
      const double s = 2 * pi * f / o.frames_per_lap;
      // Each lap runs a little wider or narrower than the last (revisits are near, not identical).
      const double lap_scale = 1 + 0.02 * std::sin(1.7 * f / o.frames_per_lap);
      const double x = o.a * lap_scale * std::cos(s), y = o.b * lap_scale * std::sin(s);
      const double th = std::atan2(o.b * std::cos(s), -o.a * std::sin(s));
      Pose p{x, y, th, 0, 0};
      if (f > 0) {
        const double v = std::hypot(x - prev_x, y - prev_y) / o.dt;
        double dth = th - prev_th;
        while (dth > pi) dth -= 2 * pi;
        while (dth <= -pi) dth += 2 * pi;
        const double w = dth / o.dt;
        p.v = v * (1 + o.v_scale_error) * (1 + o.noise * g(rng));
        p.omega = w * (1 + o.noise * g(rng)) + o.omega_bias;
      }
      poses_.push_back(p);
      prev_x = x;
      prev_y = y;
      prev_th = th;
    }
  }
  std::string kind() const override { return "panoramic"; }
  std::string path() const override { return "synthetic-loop"; }
  std::size_t size() const override { return poses_.size(); }
  bool has_ground_truth() const override { return true; }
  bool has_odometry() const override { return !no_odometry_; }
  int frames_per_lap() const { return o_.frames_per_lap; }

  // Bad-input knobs for the tests.
  std::size_t resize_at_ = 0;          // frame from which images are 8 columns wider (0: never)
  std::size_t missing_odometry_at_ = 0;  // frame without an odometry row (0: none)
  bool no_odometry_ = false;             // the dataset has no odometry at all

  Frame frame(std::size_t i) const override {
    const Pose& p = poses_.at(i);
    Frame f;
    f.index = std::int64_t(i);
    f.timestamp = double(i) * o_.dt;
    f.left = render(p.x, p.y, p.th, resize_at_ && i >= resize_at_ ? o_.width + 8 : o_.width);
    if (!(missing_odometry_at_ && i == missing_odometry_at_)) f.odometry = Odometry{p.v, p.omega};
    Eigen::Matrix<double, 3, 4> T = Eigen::Matrix<double, 3, 4>::Zero();
    T(0, 0) = std::cos(p.th);
    T(0, 1) = -std::sin(p.th);
    T(1, 0) = std::sin(p.th);
    T(1, 1) = std::cos(p.th);
    T(2, 2) = 1;
    T(0, 3) = p.x;
    T(1, 3) = p.y;
    f.ground_truth = T;
    return f;
  }

  cv::Mat render(double x, double y, double th, int width) const {
    const double pi = std::numbers::pi;
    cv::Mat img(o_.height, width, CV_8UC1);
    const int horizon = o_.height / 2;
    for (int c = 0; c < width; ++c) {
      const double a = th + pi - 2 * pi * (c + 0.5) / width;
      const double dx = std::cos(a), dy = std::sin(a);
      // Distant skyline: depends on the bearing only.
      const double sky_h = 4 + 3 * std::sin(3 * a) + 2 * std::sin(7 * a + 1);
      double best = 1e9;
      const Pillar* hit = nullptr;
      for (const Pillar& q : pillars_) {
        const double px = q.x - x, py = q.y - y;
        const double t = px * dx + py * dy;
        if (t <= 0.2) continue;
        const double d2 = px * px + py * py - t * t;
        if (d2 > q.r * q.r) continue;
        const double tt = t - std::sqrt(q.r * q.r - d2);
        if (tt < best) {
          best = tt;
          hit = &q;
        }
      }
      for (int r = 0; r < o_.height; ++r) {
        double v;
        if (r > horizon) {  // textured ground, seen at the distance where this row meets it
          const double dist = 1.2 * horizon / double(r - horizon);
          const double gx = x + dist * dx, gy = y + dist * dy;
          v = 100 + 35 * std::sin(1.3 * gx + 0.4 * std::sin(0.7 * gy)) * std::cos(1.1 * gy - 0.3 * gx) +
              25 * std::sin(0.37 * gx * gy / (1 + 0.05 * (gx * gx + gy * gy)));
        } else if (r == horizon) v = 90;
        else if (horizon - r < sky_h) v = 60;                       // skyline
        else v = 180 + 1.5 * r;                                     // sky
        if (hit) {
          const double top = horizon - std::atan(hit->h / best) / (pi / 2) * horizon * 2.2;
          const double bottom = horizon + std::atan(0.5 / best) / (pi / 2) * horizon * 1.5;
          if (r >= top && r <= bottom) {  // stripes around the pillar
            const double ang = std::atan2(y + best * dy - hit->y, x + best * dx - hit->x);
            v = hit->grey + 40 * std::sin(5 * ang + hit->h);
          }
        }
        img.at<std::uint8_t>(r, c) = std::uint8_t(std::clamp(v, 0.0, 255.0));
      }
    }
    return img;
  }

 private:
  struct Pillar {
    double x, y, r, grey, h;
  };
  struct Pose {
    double x, y, th, v, omega;
  };
  WorldOptions o_;
  std::vector<Pillar> pillars_;
  std::vector<Pose> poses_;
};

}  // namespace adequa::ratslam::testing
