#include "harness/data/synth/render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>
#include <vector>

namespace adequa::synthworld {

namespace {
constexpr double kPi = 3.14159265358979323846;

// One wall crossing of a column's ray plane: the ray enters box `box` at t_in through a face with
// outward normal (nx, ny) and leaves at t_out.
struct Hit {
  float t_in, t_out, height;
  float u;          // texture coordinate along the wall, metres
  float lod;        // mip level of the facade texture
  float shade;      // sun shading of the face
  std::int32_t box;
  std::uint8_t end_face;  // car: 1 when the face is a short (front/back) face
};

// The rays of one column: origin + t·dir (dir not normalised for the pinhole, so that t is the
// depth), and the footprint scale: a pixel at parameter t covers about t·fp_per_t metres.
struct Column {
  Eigen::Vector2d dir;
  double fp_per_t;
  double dir_norm;
};

struct Scene {
  const World& w;
  double cx, cy, cz;   // camera centre
  double fy, v0;       // row slope (v0 − v)/fy
  std::vector<int> boxes;  // candidate boxes
};

float sky_intensity(double slope) {
  double e = std::atan(std::max(slope, 0.0));
  return static_cast<float>(0.92 - 0.30 * std::min(1.0, e / 1.1));
}

float car_intensity(const Box& b, const Hit& h, double z) {
  double tint = b.tint;
  double top = b.height;
  double len_along = h.u;  // metres from the face's left edge
  if (z < 0.3) {
    if (!h.end_face && ((len_along > 0.5 && len_along < 1.2) || (len_along > 3.0 && len_along < 3.7))) return 0.05f;
    return 0.10f;
  }
  if (z < 0.95) {
    if (z > 0.60 && z < 0.63) return 0.85f;
    if (h.end_face && z > 0.62 && z < 0.8 && (len_along < 0.45 || len_along > 1.35)) return 0.9f;
    return static_cast<float>(tint);
  }
  if (z > top - 0.08) return static_cast<float>(tint * 0.8);
  if (h.end_face) return (len_along > 0.2 && len_along < 1.6) ? 0.13f : static_cast<float>(tint);
  if (len_along > 1.0 && len_along < 3.5 && !(len_along > 2.2 && len_along < 2.35)) return 0.12f;
  return static_cast<float>(tint);
}

float wall_intensity(const World& w, const Box& b, const Hit& h, double z) {
  if (w.flat) return w.flat_box;
  switch (b.material) {
    case Material::Facade: {
      const Texture& t = w.facades[static_cast<std::size_t>(b.style)];
      float v = t.sample(h.u / t.texel, z / t.texel, h.lod);
      // A dark cornice just under the roof line.
      if (z > b.height - 0.35) v *= 0.7f;
      return v * b.tint * h.shade;
    }
    case Material::Pole:
      return static_cast<float>((z > b.height - 0.35 ? 0.75 : 0.22) * b.tint * h.shade);
    case Material::Car:
      return car_intensity(b, h, z) * h.shade;
  }
  return 0.5f;
}

// The hits of one column, sorted by entry, cut after the first wall that hides everything above
// the ground for every row (its top is above the highest ray).
void cast_column(const Scene& sc, const Column& col, double max_slope, std::vector<Hit>& out) {
  out.clear();
  const double ox = sc.cx, oy = sc.cy, dx = col.dir.x(), dy = col.dir.y();
  const double inf = std::numeric_limits<double>::infinity();
  const auto& boxes = sc.w.boxes();
  for (int bi : sc.boxes) {
    const Box& b = boxes[static_cast<std::size_t>(bi)];
    double tx0, tx1, ty0, ty1;
    if (std::abs(dx) < 1e-12) {
      if (ox < b.x0 || ox > b.x1) continue;
      tx0 = -inf, tx1 = inf;
    } else {
      double a = (b.x0 - ox) / dx, c = (b.x1 - ox) / dx;
      tx0 = std::min(a, c), tx1 = std::max(a, c);
    }
    if (std::abs(dy) < 1e-12) {
      if (oy < b.y0 || oy > b.y1) continue;
      ty0 = -inf, ty1 = inf;
    } else {
      double a = (b.y0 - oy) / dy, c = (b.y1 - oy) / dy;
      ty0 = std::min(a, c), ty1 = std::max(a, c);
    }
    double tin = std::max(tx0, ty0), tout = std::min(tx1, ty1);
    if (!(tin < tout) || tin <= 0.05) continue;
    Hit h;
    h.t_in = static_cast<float>(tin);
    h.t_out = static_cast<float>(tout);
    h.height = static_cast<float>(b.height);
    h.box = bi;
    bool xface = tx0 > ty0;
    Eigen::Vector2d n = xface ? Eigen::Vector2d(dx > 0 ? -1 : 1, 0) : Eigen::Vector2d(0, dy > 0 ? -1 : 1);
    double px = ox + tin * dx, py = oy + tin * dy;
    // Along-wall coordinate increasing to the right of a viewer facing the wall.
    double along = px * (-n.y()) + py * n.x();
    double cosi = std::abs(n.dot(col.dir)) / col.dir_norm;
    double fp_v = tin * col.fp_per_t, fp_h = fp_v / std::max(cosi, 0.05);
    double fp = std::min(fp_h, 3 * fp_v);
    if (b.material == Material::Car) {
      // Local coordinate from the face's left corner, and whether it is a short face.
      double left_x = n.y() > 0 ? b.x1 : b.x0;  // for a y-face, left corner depends on the normal
      double left_y = n.x() > 0 ? b.y0 : b.y1;
      double lx = xface ? std::abs(py - left_y) : std::abs(px - left_x);
      double face_len = xface ? (b.y1 - b.y0) : (b.x1 - b.x0);
      double other = xface ? (b.x1 - b.x0) : (b.y1 - b.y0);
      h.u = static_cast<float>(lx);
      h.end_face = face_len < other ? 1 : 0;
    } else {
      h.u = static_cast<float>(along + b.u_offset);
      h.end_face = 0;
    }
    const double texel = sc.w.flat || sc.w.facades.empty() ? 0.04 : sc.w.facades[0].texel;
    h.lod = static_cast<float>(std::log2(std::max(fp / texel, 1e-6)));
    double ns = n.dot(sc.w.sun_dir);
    h.shade = static_cast<float>(0.55 + 0.45 * (0.5 + 0.5 * ns));
    out.push_back(h);
  }
  std::sort(out.begin(), out.end(), [](const Hit& a, const Hit& b) { return a.t_in < b.t_in || (a.t_in == b.t_in && a.box < b.box); });
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i].height >= sc.cz + max_slope * out[i].t_in) {
      out.resize(i + 1);
      break;
    }
  }
}

struct Lut {
  std::array<float, 4097> v;
  Lut(double gain, double gamma) {
    for (int i = 0; i <= 4096; ++i) v[static_cast<std::size_t>(i)] = static_cast<float>(255.0 * gain * std::pow(i / 4096.0, gamma));
  }
  float operator()(float x) const {
    int i = static_cast<int>(std::clamp(x, 0.0f, 1.0f) * 4096.0f + 0.5f);
    return v[static_cast<std::size_t>(i)];
  }
};

// Shared body of both camera models: `cols[u]` gives each column's ray plane, slope(v) each
// row's elevation slope.
cv::Mat render_columns(const World& w, const Scene& sc, const std::vector<Column>& cols, int height,
                       const std::vector<double>& slopes, const RenderOptions& opt, cv::Mat* depth) {
  const int width = static_cast<int>(cols.size());
  double max_slope = *std::max_element(slopes.begin(), slopes.end());
  std::vector<std::vector<Hit>> hits(static_cast<std::size_t>(width));
  cv::parallel_for_(cv::Range(0, width), [&](const cv::Range& r) {
    for (int u = r.start; u < r.end; ++u) cast_column(sc, cols[static_cast<std::size_t>(u)], max_slope, hits[static_cast<std::size_t>(u)]);
  });
  cv::Mat img(height, width, CV_8UC1);
  if (depth) depth->create(height, width, CV_32F);
  Lut lut(opt.gain, opt.gamma);
  const auto& boxes = w.boxes();
  const float inf = std::numeric_limits<float>::infinity();
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& r) {
    for (int v = r.start; v < r.end; ++v) {
      const double s = slopes[static_cast<std::size_t>(v)];
      std::uint8_t* row = img.ptr<std::uint8_t>(v);
      float* drow = depth ? depth->ptr<float>(v) : nullptr;
      // Ground along this row: same parameter t for every column (t = cz / −s).
      const double tg = s < 0 ? sc.cz / -s : inf;
      for (int u = 0; u < width; ++u) {
        const Column& col = cols[static_cast<std::size_t>(u)];
        float I = 0, t_hit = inf;
        bool done = false;
        for (const Hit& h : hits[static_cast<std::size_t>(u)]) {
          double z = sc.cz + s * h.t_in;
          if (z < 0) break;  // the ray meets the ground before this wall
          const Box& b = boxes[static_cast<std::size_t>(h.box)];
          if (z <= h.height) {
            I = wall_intensity(w, b, h, z);
            t_hit = h.t_in;
            done = true;
            break;
          }
          if (s < 0) {
            double tr = (sc.cz - h.height) / -s;
            if (tr < h.t_out) {  // over the near wall and down onto the roof
              I = w.flat ? w.flat_box : static_cast<float>(b.material == Material::Car ? b.tint * 0.9 : 0.3);
              t_hit = static_cast<float>(tr);
              done = true;
              break;
            }
          }
        }
        if (!done) {
          if (s < 0) {
            double gx = sc.cx + tg * col.dir.x(), gy = sc.cy + tg * col.dir.y();
            double dist = tg * col.dir_norm;
            double lateral = tg * col.fp_per_t;
            double along = lateral * dist / sc.cz;
            I = ground_intensity(w, gx, gy, std::min(along, 2 * lateral));
            t_hit = static_cast<float>(tg);
          } else {
            I = w.flat ? w.flat_sky : sky_intensity(s);
          }
        }
        float out = lut(I);
        if (opt.noise_sigma > 0) {
          std::uint64_t hsh = hash64(opt.noise_seed ^ (static_cast<std::uint64_t>(v) * 1000003ULL + static_cast<std::uint64_t>(u)));
          // Triangular noise of standard deviation sigma from two uniforms.
          double n1 = static_cast<double>(hsh & 0xFFFF) / 65536.0, n2 = static_cast<double>((hsh >> 16) & 0xFFFF) / 65536.0;
          out += static_cast<float>((n1 + n2 - 1.0) * opt.noise_sigma * 2.449489742783178);
        }
        row[u] = static_cast<std::uint8_t>(std::clamp(std::lround(out), 0L, 255L));
        if (drow) drow[u] = t_hit;
      }
    }
  });
  return img;
}

std::vector<int> candidate_boxes(const World& w, const CameraPose& pose, const RenderOptions& opt, const Eigen::Vector2d* forward) {
  std::vector<int> out;
  const auto& boxes = w.boxes();
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Box& b = boxes[i];
    double dx = std::max({b.x0 - pose.x, 0.0, pose.x - b.x1}), dy = std::max({b.y0 - pose.y, 0.0, pose.y - b.y1});
    if (dx * dx + dy * dy > opt.max_range * opt.max_range) continue;
    if (forward) {
      // Entirely behind a pinhole camera: every corner has negative depth.
      bool any_front = false;
      for (double x : {b.x0, b.x1})
        for (double y : {b.y0, b.y1})
          if ((x - pose.x) * forward->x() + (y - pose.y) * forward->y() > 0) any_front = true;
      if (!any_front) continue;
    }
    out.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace

double CylinderCamera::f() const { return width / (2 * kPi); }

cv::Mat render(const World& w, const PinholeCamera& cam, const CameraPose& pose, const RenderOptions& opt, cv::Mat* depth) {
  Eigen::Vector2d fwd(std::cos(pose.yaw), std::sin(pose.yaw)), right(std::sin(pose.yaw), -std::cos(pose.yaw));
  Scene sc{w, pose.x, pose.y, pose.z, cam.fy, cam.cy, candidate_boxes(w, pose, opt, &fwd)};
  std::vector<Column> cols(static_cast<std::size_t>(cam.width));
  for (int u = 0; u < cam.width; ++u) {
    Eigen::Vector2d d = fwd + right * ((u - cam.cx) / cam.fx);
    cols[static_cast<std::size_t>(u)] = {d, 1.0 / cam.fx, d.norm()};
  }
  std::vector<double> slopes(static_cast<std::size_t>(cam.height));
  for (int v = 0; v < cam.height; ++v) slopes[static_cast<std::size_t>(v)] = (cam.cy - v) / cam.fy;
  return render_columns(w, sc, cols, cam.height, slopes, opt, depth);
}

cv::Mat render(const World& w, const CylinderCamera& cam, const CameraPose& pose, const RenderOptions& opt, cv::Mat* depth) {
  Scene sc{w, pose.x, pose.y, pose.z, cam.f(), cam.cy(), candidate_boxes(w, pose, opt, nullptr)};
  std::vector<Column> cols(static_cast<std::size_t>(cam.width));
  for (int u = 0; u < cam.width; ++u) {
    double az = pose.yaw + kPi - 2 * kPi * (u + 0.5) / cam.width;
    cols[static_cast<std::size_t>(u)] = {Eigen::Vector2d(std::cos(az), std::sin(az)), 1.0 / cam.f(), 1.0};
  }
  std::vector<double> slopes(static_cast<std::size_t>(cam.height));
  for (int v = 0; v < cam.height; ++v) slopes[static_cast<std::size_t>(v)] = (cam.cy() - v) / cam.f();
  return render_columns(w, sc, cols, cam.height, slopes, opt, depth);
}

std::optional<Eigen::Vector2d> project(const PinholeCamera& cam, const CameraPose& pose, const Eigen::Vector3d& p) {
  Eigen::Vector2d fwd(std::cos(pose.yaw), std::sin(pose.yaw)), right(std::sin(pose.yaw), -std::cos(pose.yaw));
  Eigen::Vector2d d(p.x() - pose.x, p.y() - pose.y);
  double Z = d.dot(fwd), X = d.dot(right), Y = -(p.z() - pose.z);
  if (Z <= 1e-9) return std::nullopt;
  return Eigen::Vector2d(cam.cx + cam.fx * X / Z, cam.cy + cam.fy * Y / Z);
}

Eigen::Vector2d project(const CylinderCamera& cam, const CameraPose& pose, const Eigen::Vector3d& p) {
  double dx = p.x() - pose.x, dy = p.y() - pose.y;
  double az = std::atan2(dy, dx) - pose.yaw;
  // u + 0.5 = width (π − az)/(2π), az wrapped so that u falls in [−0.5, width − 0.5).
  double uu = cam.width * (kPi - az) / (2 * kPi) - 0.5;
  uu = uu - cam.width * std::floor((uu + 0.5) / cam.width);
  double dist = std::hypot(dx, dy);
  return Eigen::Vector2d(uu, cam.cy() - cam.f() * (p.z() - pose.z) / dist);
}

}  // namespace adequa::synthworld
