#include "harness/data/synth/world.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "harness/util/error.hpp"

namespace adequa::synthworld {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Fractional part in [0, 1) for any sign.
double fract(double x) { return x - std::floor(x); }

// Periodic value noise on an integer lattice of period `period` cells (so textures tile).
double lattice(std::uint64_t seed, int ix, int iy, int period) {
  ix = ((ix % period) + period) % period;
  iy = ((iy % period) + period) % period;
  std::uint64_t h = hash64(seed ^ (static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL) ^ (static_cast<std::uint64_t>(iy) << 32));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0;
}

double value_noise(std::uint64_t seed, double x, double y, int period) {
  int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  double fx = x - ix, fy = y - iy;
  double sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  double a = lattice(seed, ix, iy, period), b = lattice(seed, ix + 1, iy, period);
  double c = lattice(seed, ix, iy + 1, period), d = lattice(seed, ix + 1, iy + 1, period);
  return (a + (b - a) * sx) * (1 - sy) + (c + (d - c) * sx) * sy;
}

// Sum of octaves from `cell0` texels per lattice cell down to 2 texels: multi-scale structure.
double fbm(std::uint64_t seed, int side, int x, int y, int cell0, double gain) {
  double sum = 0, amp = 1, norm = 0;
  for (int cell = cell0; cell >= 2; cell /= 2) {
    sum += amp * value_noise(seed + static_cast<std::uint64_t>(cell), static_cast<double>(x) / cell, static_cast<double>(y) / cell, side / cell);
    norm += amp;
    amp *= gain;
  }
  return sum / norm;
}

Texture make_texture(int side, double texel) {
  Texture t;
  t.texel = texel;
  t.sides = {side};
  t.levels.emplace_back(static_cast<std::size_t>(side) * side, 0.0f);
  return t;
}

float clamp01(double v) { return static_cast<float>(std::clamp(v, 0.0, 1.0)); }

}  // namespace

std::uint64_t hash64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::uint64_t Rng::next() {
  s_ += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = s_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

int Rng::integer(int lo, int hi) { return lo + static_cast<int>(next() % static_cast<std::uint64_t>(hi - lo + 1)); }

double Rng::gaussian() {
  // Box-Muller; u1 in (0, 1].
  double u1 = 1.0 - uniform(), u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
}

// ------------------------------------------------------------------------------------- Texture

void Texture::build_mips() {
  levels.resize(1);
  sides.resize(1);
  while (sides.back() > 1) {
    int s = sides.back(), h = s / 2;
    const auto& src = levels.back();
    std::vector<float> dst(static_cast<std::size_t>(h) * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < h; ++x)
        dst[y * h + x] = 0.25f * (src[(2 * y) * s + 2 * x] + src[(2 * y) * s + 2 * x + 1] + src[(2 * y + 1) * s + 2 * x] + src[(2 * y + 1) * s + 2 * x + 1]);
    levels.push_back(std::move(dst));
    sides.push_back(h);
  }
}

float Texture::sample(double u, double v, double lod) const {
  int nl = static_cast<int>(levels.size());
  if (lod < 0) lod = 0;
  int l0 = static_cast<int>(lod);
  float w1 = static_cast<float>(lod - l0);
  if (l0 >= nl - 1) {
    l0 = nl - 1;
    w1 = 0;
  }
  auto bilinear = [&](int l) {
    int s = sides[l], mask = s - 1;
    double scale = 1.0 / static_cast<double>(1 << l);
    // Texel centres sit at integer + 0.5 of each level.
    double x = u * scale - 0.5, y = v * scale - 0.5;
    double fx0 = std::floor(x), fy0 = std::floor(y);
    int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
    float fx = static_cast<float>(x - fx0), fy = static_cast<float>(y - fy0);
    const float* d = levels[l].data();
    int xa = x0 & mask, xb = (x0 + 1) & mask, ya = y0 & mask, yb = (y0 + 1) & mask;
    float a = d[ya * s + xa], b = d[ya * s + xb], c = d[yb * s + xa], e = d[yb * s + xb];
    return (a + (b - a) * fx) * (1 - fy) + (c + (e - c) * fx) * fy;
  };
  float r = bilinear(l0);
  if (w1 > 0) r += w1 * (bilinear(l0 + 1) - r);
  return r;
}

// --------------------------------------------------------------------------------------- Route

RouteKind parse_route_kind(const std::string& s) {
  if (s == "block") return RouteKind::Block;
  if (s == "figure8") return RouteKind::FigureEight;
  throw InputError("--route", "\"" + s + "\"", "block or figure8");
}

std::string to_string(RouteKind k) { return k == RouteKind::Block ? "block" : "figure8"; }

Route::Route(const std::vector<Eigen::Vector2d>& c, double R) {
  const std::size_t n = c.size();
  std::vector<Eigen::Vector2d> entry(n), exit(n);
  std::vector<double> turn(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector2d din = (c[i] - c[(i + n - 1) % n]).normalized();
    Eigen::Vector2d dout = (c[(i + 1) % n] - c[i]).normalized();
    double th = std::atan2(din.x() * dout.y() - din.y() * dout.x(), din.dot(dout));
    double T = std::abs(th) < 1e-12 ? 0.0 : R * std::tan(std::abs(th) / 2);
    turn[i] = th;
    entry[i] = c[i] - din * T;
    exit[i] = c[i] + dout * T;
  }
  double s = 0;
  Eigen::Vector2d d0 = (c[1 % n] - c[0]).normalized();
  double yaw = std::atan2(d0.y(), d0.x());
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t j = (i + 1) % n;
    double len = (entry[j] - exit[i]).norm();
    pieces_.push_back({s, len, exit[i], yaw, 0.0});
    s += len;
    if (std::abs(turn[j]) > 1e-12) {
      double alen = R * std::abs(turn[j]);
      pieces_.push_back({s, alen, entry[j], yaw, (turn[j] > 0 ? 1.0 : -1.0) / R});
      s += alen;
      yaw += turn[j];
    }
  }
  length_ = s;
  winding_ = std::round((yaw - std::atan2(d0.y(), d0.x())) / (2 * kPi));
}

PlanarPose Route::pose(double s) const {
  double lap = std::floor(s / length_);
  double r = s - lap * length_;
  auto it = std::upper_bound(pieces_.begin(), pieces_.end(), r, [](double v, const Piece& p) { return v < p.s0; });
  const Piece& p = *(it == pieces_.begin() ? it : it - 1);
  double ds = std::clamp(r - p.s0, 0.0, p.len);
  PlanarPose out;
  if (p.curvature == 0) {
    out.x = p.p0.x() + ds * std::cos(p.yaw0);
    out.y = p.p0.y() + ds * std::sin(p.yaw0);
    out.yaw = p.yaw0;
  } else {
    double yaw = p.yaw0 + p.curvature * ds;
    out.x = p.p0.x() + (std::sin(yaw) - std::sin(p.yaw0)) / p.curvature;
    out.y = p.p0.y() - (std::cos(yaw) - std::cos(p.yaw0)) / p.curvature;
    out.yaw = yaw;
  }
  out.yaw += lap * winding_ * 2 * kPi;
  return out;
}

json Route::to_json() const {
  json pieces = json::array();
  for (const auto& p : pieces_)
    pieces.push_back({{"s0", p.s0}, {"length", p.len}, {"x0", p.p0.x()}, {"y0", p.p0.y()}, {"yaw0", p.yaw0}, {"curvature", p.curvature}});
  return {{"length", length_}, {"winding", winding_}, {"pieces", pieces}};
}

// --------------------------------------------------------------------------------------- World

World World::empty(double ground_level_grey) {
  World w;
  w.flat = true;
  w.flat_ground = static_cast<float>(ground_level_grey);
  w.params_.lap_length = 100;
  w.block_x_ = w.block_y_ = 1e6;
  w.route_ = Route({{0, 0}, {30, 0}, {30, 20}, {0, 20}}, 5);
  return w;
}

World::World(const WorldParams& p) : params_(p) {
  if (!(p.lap_length > 0)) throw InputError("world.lap_length", fmt::format("{}", p.lap_length), "a positive length");
  // Blocks 1.25 times wider than deep; sides from the requested lap length, never below the
  // minimum that leaves room for roads, sidewalks and buildings.
  double b = p.route == RouteKind::Block ? p.lap_length / 4.5 : p.lap_length / 9.0;
  b = std::max(b, p.min_block_side);
  double a = std::max(1.25 * b, p.min_block_side);
  block_x_ = a;
  block_y_ = b;
  std::vector<Eigen::Vector2d> nodes;
  if (p.route == RouteKind::Block) {
    nodes = {{0, 0}, {a, 0}, {a, b}, {0, b}};
    grid_x0_ = -2, grid_x1_ = 3, grid_y0_ = -2, grid_y1_ = 3;
  } else {
    // Around the left block counter-clockwise and the right one clockwise, sharing the middle
    // road (driven north twice per lap): a figure-eight on the street grid.
    nodes = {{0, 0}, {a, 0}, {a, b}, {2 * a, b}, {2 * a, 0}, {a, 0}, {a, b}, {0, b}};
    grid_x0_ = -2, grid_x1_ = 4, grid_y0_ = -2, grid_y1_ = 3;
  }
  // Drive in the right-hand lane: offset each corner to the right of both adjacent edges.
  std::vector<Eigen::Vector2d> lane(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    std::size_t n = nodes.size();
    Eigen::Vector2d din = (nodes[i] - nodes[(i + n - 1) % n]).normalized();
    Eigen::Vector2d dout = (nodes[(i + 1) % n] - nodes[i]).normalized();
    Eigen::Vector2d nin(din.y(), -din.x()), nout(dout.y(), -dout.x());
    lane[i] = nodes[i] + p.lane_offset * (std::abs(din.dot(dout)) > 0.999 ? nin : Eigen::Vector2d(nin + nout));
  }
  route_ = Route(lane, p.turn_radius);
  // Start halfway along the first straight, away from any corner.
  start_s_ = 0.5 * (a - 2 * p.turn_radius);
  Rng rng(hash64(p.seed * 7919 + 17));
  double sun = rng.uniform(0, 2 * kPi);
  sun_dir = {std::cos(sun), std::sin(sun)};
  build_textures(rng);
  build_boxes(rng);
}

void World::build_textures(Rng& rng) {
  // Facade styles: floors, bays with framed windows, cornices, shop fronts, plaster or brick.
  const int side = 512;
  const double texel = 0.04;  // 20.48 m square tile
  for (int style = 0; style < 6; ++style) {
    Texture t = make_texture(side, texel);
    std::uint64_t ns = rng.next();
    double base = rng.uniform(0.42, 0.78);
    int floors = rng.integer(6, 7);
    int bays = rng.integer(6, 8);
    int floor_h = side / floors, bay_w = side / bays;
    double win_w = rng.uniform(0.38, 0.6) * bay_w, win_h = rng.uniform(0.42, 0.58) * floor_h;
    double sill = 0.3 * floor_h;
    bool brick = rng.uniform() < 0.4;
    bool dark_frames = rng.uniform() < 0.35;
    double frame_grey = dark_frames ? 0.18 : 0.88;
    bool shutters = rng.uniform() < 0.35;
    double shutter_grey = rng.uniform(0.2, 0.6);
    std::vector<float>& d = t.levels[0];
    for (int y = 0; y < side; ++y) {
      int floor = y / floor_h, fy = y % floor_h;
      for (int x = 0; x < side; ++x) {
        int bay = x / bay_w, bx = x % bay_w;
        double v = base * (1.0 + 0.10 * fbm(ns, side, x, y, 64, 0.6));
        if (brick) {
          int row = y / 2, off = (row % 2) * 3;
          bool mortar = (y % 2 == 0) || ((x + off) % 6 == 0);
          v *= mortar ? 0.82 : 1.0 + 0.06 * lattice(ns + 5, (x + off) / 6, row, 4096);
        }
        // Cornice at each floor line: a light band with a shadow under it.
        if (fy < 3) v = base * 1.18;
        else if (fy < 5) v = base * 0.7;
        double cx = bx - 0.5 * bay_w;
        if (floor == 0) {
          // Shop fronts on the ground floor; every third bay a door.
          bool door = (bay % 3) == 1;
          double w = door ? 0.34 * bay_w : 0.82 * bay_w;
          double top = door ? 0.8 * floor_h : 0.85 * floor_h, bottom = door ? 0.0 : 0.12 * floor_h;
          if (std::abs(cx) < w / 2 && fy > bottom && fy < top) {
            bool fr = std::abs(cx) > w / 2 - 2 || fy < bottom + 2 || fy > top - 2;
            double glass = 0.10 + 0.18 * (static_cast<double>(hash64(ns + bay) >> 40) / 16777216.0);
            v = fr ? frame_grey : glass + 0.05 * fbm(ns + 9, side, x, y, 16, 0.5);
          }
        } else {
          double wy = fy - sill;
          if (std::abs(cx) < win_w / 2 && wy > 0 && wy < win_h) {
            bool fr = std::abs(cx) > win_w / 2 - 2 || wy < 2 || wy > win_h - 2;
            bool mullion = std::abs(cx) < 1.0 || std::abs(wy - 0.68 * win_h) < 1.0;
            std::uint64_t hw = hash64(ns ^ (static_cast<std::uint64_t>(bay) << 20) ^ static_cast<std::uint64_t>(floor));
            double glass = 0.07 + 0.30 * (static_cast<double>(hw >> 40) / 16777216.0);
            // A reflection gradient down each pane.
            glass *= 0.75 + 0.5 * (wy / win_h);
            v = (fr || mullion) ? frame_grey : glass;
          } else if (shutters && wy > 0 && wy < win_h && std::abs(cx) >= win_w / 2 && std::abs(cx) < win_w) {
            v = shutter_grey * (((static_cast<int>(wy) / 3) % 2) ? 1.0 : 0.8);
          } else if (wy < 0 && wy > -3 && std::abs(cx) < win_w / 2 + 3) {
            v = base * 1.25;  // sill
          }
        }
        d[y * side + x] = clamp01(v);
      }
    }
    t.build_mips();
    facades.push_back(std::move(t));
  }
  {
    // Asphalt: multi-scale grain, patches, light pebbles and dark stains (2 cm texels, 20.48 m).
    const int s = 1024;
    asphalt = make_texture(s, 0.02);
    std::uint64_t ns = rng.next();
    auto& d = asphalt.levels[0];
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) {
        double v = 0.30 + 0.05 * fbm(ns, s, x, y, 256, 0.8) + 0.04 * fbm(ns + 1, s, x, y, 8, 0.9);
        std::uint64_t h = hash64(ns ^ (static_cast<std::uint64_t>(y) * s + x));
        if ((h & 1023) < 12) v += 0.18;       // pebble
        else if ((h & 1023) < 18) v -= 0.10;  // pit
        d[y * s + x] = clamp01(v);
      }
    // Stains: a few dark blotches (tar patches) of 0.5-2 m.
    for (int k = 0; k < 14; ++k) {
      double cx = rng.uniform(0, s), cy = rng.uniform(0, s), r = rng.uniform(20, 90);
      for (int y = static_cast<int>(cy - r); y <= static_cast<int>(cy + r); ++y)
        for (int x = static_cast<int>(cx - r); x <= static_cast<int>(cx + r); ++x) {
          double dd = std::hypot(x - cx, y - cy) / r;
          if (dd < 1) {
            float& px = d[((y % s + s) % s) * s + ((x % s + s) % s)];
            px = clamp01(px * (0.72 + 0.28 * dd * dd));
          }
        }
    }
    asphalt.build_mips();
  }
  {
    // Paving slabs 0.64 m with dark joints.
    const int s = 512;
    paving = make_texture(s, 0.02);
    std::uint64_t ns = rng.next();
    auto& d = paving.levels[0];
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) {
        int sx = x / 32, sy = y / 32;
        bool joint = (x % 32) < 2 || (y % 32) < 2;
        double slab = 0.52 + 0.10 * lattice(ns, sx, sy, 16);
        double v = joint ? 0.30 : slab + 0.04 * fbm(ns + 3, s, x, y, 16, 0.7);
        d[y * s + x] = clamp01(v);
      }
    paving.build_mips();
  }
  {
    const int s = 512;
    grass = make_texture(s, 0.03);
    std::uint64_t ns = rng.next();
    auto& d = grass.levels[0];
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) d[y * s + x] = clamp01(0.36 + 0.10 * fbm(ns, s, x, y, 128, 0.85));
    grass.build_mips();
  }
}

void World::build_boxes(Rng& rng) {
  const double e = params_.road_half_width + params_.sidewalk;  // road centre to building line
  const double hw = params_.road_half_width;
  for (int gy = grid_y0_; gy < grid_y1_; ++gy) {
    for (int gx = grid_x0_; gx < grid_x1_; ++gx) {
      double X0 = gx * block_x_ + e, X1 = (gx + 1) * block_x_ - e;
      double Y0 = gy * block_y_ + e, Y1 = (gy + 1) * block_y_ - e;
      double half_depth = 0.5 * std::min(X1 - X0, Y1 - Y0);
      // The four sides of the block: start point, direction along, inward normal.
      struct Side {
        Eigen::Vector2d a, dir, in;
        double len;
      };
      Side sides[4] = {{{X0, Y0}, {1, 0}, {0, 1}, X1 - X0},
                       {{X1, Y0}, {0, 1}, {-1, 0}, Y1 - Y0},
                       {{X1, Y1}, {-1, 0}, {0, -1}, X1 - X0},
                       {{X0, Y1}, {0, -1}, {1, 0}, Y1 - Y0}};
      for (const Side& sd : sides) {
        double pos = 0;
        while (pos < sd.len - 2) {
          if (pos > 0 && rng.uniform() < 0.12) pos += rng.uniform(2, 5);  // a gap between buildings
          double w = std::min(rng.uniform(6, 18), sd.len - pos);
          if (w < 3) break;
          double depth = std::min(rng.uniform(8, 16), half_depth);
          double setback = rng.uniform() < 0.6 ? 0.0 : rng.uniform(0.5, 2.5);
          Eigen::Vector2d p0 = sd.a + sd.dir * pos + sd.in * setback;
          Eigen::Vector2d p1 = sd.a + sd.dir * (pos + w) + sd.in * (setback + depth);
          Box b;
          b.x0 = std::min(p0.x(), p1.x());
          b.x1 = std::max(p0.x(), p1.x());
          b.y0 = std::min(p0.y(), p1.y());
          b.y1 = std::max(p0.y(), p1.y());
          b.height = rng.uniform(6, 20);
          b.material = Material::Facade;
          b.style = rng.integer(0, static_cast<int>(facades.size()) - 1);
          b.tint = static_cast<float>(rng.uniform(0.75, 1.2));
          b.u_offset = rng.uniform(0, 20.48);
          boxes_.push_back(b);
          pos += w;
        }
        // Lamp posts on the sidewalk, 0.6 m from the curb; parked cars in the parking lane.
        // The side's road runs along sd.dir at distance e outside the block.
        Eigen::Vector2d out = -sd.in;
        double margin = 10;
        for (double s = margin + rng.uniform(0, 8); s < sd.len - margin; s += rng.uniform(18, 26)) {
          Eigen::Vector2d c = sd.a + sd.dir * s + out * (params_.sidewalk - 0.6);
          double r = 0.11;
          Box b{c.x() - r, c.y() - r, c.x() + r, c.y() + r, rng.uniform(5.5, 7.0), Material::Pole, 0, static_cast<float>(rng.uniform(0.7, 1.1)), 0};
          boxes_.push_back(b);
        }
        for (double s = 8 + rng.uniform(0, 10); s < sd.len - 8; s += 4.2 + rng.uniform(1.0, 14)) {
          if (rng.uniform() < 0.35) continue;
          double lat = params_.sidewalk + (hw - 4.9);  // car centre 4.9 m from the road centre
          Eigen::Vector2d c0 = sd.a + sd.dir * s + out * (lat - 0.9);
          Eigen::Vector2d c1 = sd.a + sd.dir * (s + 4.2) + out * (lat + 0.9);
          Box b;
          b.x0 = std::min(c0.x(), c1.x());
          b.x1 = std::max(c0.x(), c1.x());
          b.y0 = std::min(c0.y(), c1.y());
          b.y1 = std::max(c0.y(), c1.y());
          b.height = rng.uniform(1.4, 1.6);
          b.material = Material::Car;
          b.tint = static_cast<float>(rng.uniform(0.15, 0.95));
          b.u_offset = 0;
          b.style = rng.integer(0, 1000);
          boxes_.push_back(b);
        }
      }
    }
  }
}

json World::to_json() const {
  std::size_t buildings = 0, poles = 0, cars = 0;
  for (const auto& b : boxes_) {
    if (b.material == Material::Facade) ++buildings;
    else if (b.material == Material::Pole) ++poles;
    else ++cars;
  }
  return {{"seed", params_.seed},
          {"route", to_string(params_.route)},
          {"block_x_m", block_x_},
          {"block_y_m", block_y_},
          {"road_half_width_m", params_.road_half_width},
          {"sidewalk_m", params_.sidewalk},
          {"lane_offset_m", params_.lane_offset},
          {"turn_radius_m", params_.turn_radius},
          {"route_length_m", route_.length()},
          {"start_s_m", start_s_},
          {"buildings", buildings},
          {"lamp_posts", poles},
          {"parked_cars", cars},
          {"facade_styles", facades.size()},
          {"sun_azimuth_rad", std::atan2(sun_dir.y(), sun_dir.x())},
          {"frame", "x east, y north, z up (metres); yaw counter-clockwise from +x"}};
}

// ------------------------------------------------------------------------------------- Ground

namespace {
// Fraction of a pixel of footprint fp covered by a stripe |d| < half_width (box filter).
inline double coverage(double d, double half_width, double fp) {
  double f = std::max(fp, 1e-4);
  return std::clamp((half_width - std::abs(d)) / f + 0.5, 0.0, 1.0);
}
// Dashes of length `on` every `period` along a line.
inline double dash(double along, double on, double period, double fp) {
  double r = fract(along / period) * period;  // [0, period)
  double d = std::abs(r - on / 2);
  return coverage(d, on / 2, fp);
}
}  // namespace

float ground_intensity(const World& w, double x, double y, double fp) {
  if (w.flat) return w.flat_ground;
  const double a = w.block_x(), b = w.block_y();
  const double hw = w.params().road_half_width;
  double rx = x - a * std::round(x / a), ry = y - b * std::round(y / b);
  double ax = std::abs(rx), ay = std::abs(ry);
  bool road_ns = ax < hw, road_ew = ay < hw;
  double lod_fine = std::log2(std::max(fp / 0.02, 1e-6));
  if (road_ns || road_ew) {
    double v = w.asphalt.sample(x / 0.02, y / 0.02, lod_fine);
    if (road_ns && road_ew) return static_cast<float>(v);  // intersection: no markings
    // Across / along coordinates of this road.
    double across = road_ns ? rx : ry, along = road_ns ? y : x, cross_dist = road_ns ? ay : ax;
    double paint = 0;
    // Zebra crossing just outside the intersection.
    if (cross_dist > hw + 1.0 && cross_dist < hw + 4.0 && std::abs(across) < hw - 0.4) {
      double stripe = coverage(fract(across / 1.0 + 0.25) - 0.5, 0.25, fp);
      double ends = coverage(cross_dist - (hw + 2.5), 1.5, fp);
      paint = stripe * ends;
    } else {
      // Dashed centre line (3 m on, 6 m off) and solid lines between the lanes and parking.
      paint = std::max(paint, coverage(across, 0.075, fp) * dash(along, 3.0, 9.0, fp));
      paint = std::max(paint, coverage(std::abs(across) - 3.5, 0.07, fp));
    }
    return static_cast<float>(v + (0.82 - v) * paint);
  }
  double dist = std::min(ax, ay);
  if (dist < hw + 0.25) return static_cast<float>(0.62 - 0.25 * coverage(dist - hw, 0.04, fp));  // curb stone
  if (dist < hw + w.params().sidewalk) return w.paving.sample(x / 0.02, y / 0.02, lod_fine);
  return w.grass.sample(x / 0.03, y / 0.03, std::log2(std::max(fp / 0.03, 1e-6)));
}

}  // namespace adequa::synthworld
