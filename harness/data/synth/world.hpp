#pragma once
// The synthetic outdoor world the harness renders its datasets from: a grid of city blocks with
// roads (asphalt, lane markings, zebra crossings), sidewalks, buildings with procedural facades,
// lamp posts and parked cars, all axis-aligned boxes standing on the ground plane z = 0, and the
// closed route a vehicle drives through it (a block loop or a figure-eight). Everything is a pure
// function of the seed, so the same seed gives byte-identical images.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::synthworld {

// Deterministic, library-independent random numbers (splitmix64); std distributions are
// implementation-defined, which would tie the images to one standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next();
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int lo, int hi_inclusive);
  double gaussian();

 private:
  std::uint64_t s_;
};
std::uint64_t hash64(std::uint64_t x);

// A square texture of side 2^k texels covering `texel` metres each, with its mip pyramid
// (level l has side >> l), float intensities in [0, 1], wrapping in both directions.
struct Texture {
  double texel = 0.04;
  std::vector<std::vector<float>> levels;
  std::vector<int> sides;
  // Trilinear sample at texel coordinates (u, v) of level 0, with `lod` = log2 of the footprint
  // in level-0 texels.
  float sample(double u, double v, double lod) const;
  void build_mips();
};

enum class Material : std::uint8_t { Facade, Pole, Car };

struct Box {
  double x0, y0, x1, y1;  // footprint, metres, x0 < x1, y0 < y1
  double height;          // metres above the ground
  Material material = Material::Facade;
  int style = 0;           // facade texture index (Facade)
  float tint = 1.0f;       // brightness multiplier
  double u_offset = 0;     // texture offset along the wall, metres
};

enum class RouteKind { Block, FigureEight };
RouteKind parse_route_kind(const std::string& s);  // "block" | "figure8"
std::string to_string(RouteKind k);

struct WorldParams {
  std::uint64_t seed = 1;
  RouteKind route = RouteKind::Block;
  double lap_length = 300;      // requested route length per lap, metres (sides are derived from it)
  double road_half_width = 6;   // centre line to curb, metres (two 3.5 m lanes + parking)
  double sidewalk = 3;          // curb to building line, metres
  double lane_offset = 1.75;    // the vehicle drives this far right of the centre line
  double turn_radius = 7;       // fillet radius at corners, metres
  double min_block_side = 32;   // road centre to road centre, metres
};

struct PlanarPose {
  double x = 0, y = 0, yaw = 0;  // yaw from +x, counter-clockwise, radians
};

// A closed route: straight segments joined by circular arcs (constant curvature each).
class Route {
 public:
  Route() = default;
  explicit Route(const std::vector<Eigen::Vector2d>& corners, double radius);
  double length() const { return length_; }
  // Pose at arc length s (wrapped to one lap); yaw is continuous along the lap and
  // unwrapped over laps (yaw(s + L) = yaw(s) + winding·2π).
  PlanarPose pose(double s) const;
  double winding() const { return winding_; }  // net turns per lap (+1 counter-clockwise)
  json to_json() const;

 private:
  struct Piece {
    double s0, len;
    Eigen::Vector2d p0;
    double yaw0;
    double curvature;  // 1/radius, signed (+ left); 0 for straight
  };
  std::vector<Piece> pieces_;
  double length_ = 0, winding_ = 0;
};

class World {
 public:
  explicit World(const WorldParams& params);
  // An empty world (flat grey ground, sky) for geometry tests; add boxes yourself.
  static World empty(double ground_level_grey = 0.3);

  const WorldParams& params() const { return params_; }
  const Route& route() const { return route_; }
  const std::vector<Box>& boxes() const { return boxes_; }
  std::vector<Box>& boxes() { return boxes_; }
  double block_x() const { return block_x_; }
  double block_y() const { return block_y_; }
  double start_s() const { return start_s_; }  // arc length where the vehicle starts
  json to_json() const;

  // Materials (public for the renderer).
  std::vector<Texture> facades;
  Texture asphalt, paving, grass;
  Eigen::Vector2d sun_dir{0.6, 0.8};  // horizontal sun direction (unit)
  bool flat = false;                  // geometry-test world: no textures, no markings
  float flat_ground = 0.3f, flat_box = 0.9f, flat_sky = 0.6f;

 private:
  World() = default;
  void build_textures(Rng& rng);
  void build_boxes(Rng& rng);
  WorldParams params_;
  Route route_;
  std::vector<Box> boxes_;
  double block_x_ = 0, block_y_ = 0, start_s_ = 0;
  int grid_x0_ = 0, grid_x1_ = 0, grid_y0_ = 0, grid_y1_ = 0;  // block cells [x0, x1) × [y0, y1)
};

// Ground appearance at world point (x, y) with pixel footprint fp (metres), no lighting.
float ground_intensity(const World& w, double x, double y, double fp);

}  // namespace adequa::synthworld
