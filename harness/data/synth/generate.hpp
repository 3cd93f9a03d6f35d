#pragma once
// `adequa dataset synth`: drives a vehicle around a World's route for a number of laps and writes
// what its sensors saw, in the formats the readers take: a KITTI odometry folder for the stereo
// rig, a panoramic folder (images/, odometry.csv, groundtruth.csv) for the RatSLAM rig, both with
// meta.json (seed, world, rig, laps, frames, which frames revisit which places).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "harness/data/synth/render.hpp"
#include "harness/data/synth/world.hpp"
#include "harness/util/json.hpp"

namespace adequa::synthworld {

enum class RigKind { Stereo, Panoramic };
RigKind parse_rig_kind(const std::string& s);  // "stereo" | "panoramic"

// Wheel odometry errors: v_meas = v·(1 + v_scale) + N(0, sigma_v), ω_meas = ω + omega_bias +
// N(0, sigma_omega); dead reckoning with them drifts.
struct OdometryNoise {
  double sigma_v = 0.05;        // m/s
  double sigma_omega = 0.01;    // rad/s
  double v_scale = 0.02;        // relative
  double omega_bias = 0.005;    // rad/s
  json to_json() const;
};
// "none" or "SIGMA_V,SIGMA_OMEGA[,V_SCALE,OMEGA_BIAS]".
OdometryNoise parse_odometry_noise(const std::string& s);

struct SynthOptions {
  RigKind kind = RigKind::Stereo;
  int frames = 0;                    // 0: from the default lap length and the speed
  int laps = 1;
  std::uint64_t seed = 1;
  std::optional<double> speed;       // m/s; default 8 (stereo) or 2 (panoramic)
  std::string lighting = "laps";     // "none" | "laps" (gain and gamma change per lap)
  int width = 0, height = 0;         // 0: the rig's default (1241x376, 600x150)
  double rate_hz = 10;
  RouteKind route = RouteKind::Block;
  OdometryNoise odometry;
  double sensor_noise = 1.0;         // grey levels
  bool progress = true;
  bool force = false;                // replace an existing output folder
  // A stretch of the drive: only frames [first_frame, last_frame) of the world that the options
  // above describe, written from 000000.png on, bit-identical to those frames of the whole
  // dataset (same world, drive and noise seeds); ground truth relative to the stretch's first
  // frame. last_frame 0: to the end. For tests and checks of one place of a long world.
  int first_frame = 0, last_frame = 0;
  void validate() const;             // InputError naming the option
};

// The sampled drive: per frame the vehicle pose, arc length, lap, and the lighting of its lap.
struct Drive {
  std::vector<PlanarPose> poses;  // world frame, yaw continuous
  std::vector<double> s, times;
  std::vector<int> lap;
  std::vector<double> lap_gain, lap_gamma;
  double step = 0, speed = 0;
};
Drive plan_drive(const World& w, const SynthOptions& opt);

struct Revisit {
  int frame, first_visit_frame;
  double distance;
};
// Each frame that comes back to an earlier place (within `radius` of a frame at least
// `min_separation` metres of path before it, heading within 60°) lists the first visit of the
// nearest such frame.
std::vector<Revisit> find_revisits(const Drive& d, double radius, double min_separation);

// World parameters for the options (lap length from frames, laps and speed).
WorldParams world_params_for(const SynthOptions& opt);

// The stereo rig's two cameras at a vehicle pose (left at −b/2, right at +b/2 across the vehicle).
std::pair<CameraPose, CameraPose> stereo_cameras(const PlanarPose& vehicle, double baseline, double height);

// Writes the dataset into `out` (created; an existing non-empty folder is an InputError unless
// force). Everything goes to a temporary sibling folder renamed into place at the end, so an
// error or an interruption leaves nothing. Returns meta.json.
json generate_dataset(const SynthOptions& opt, const std::filesystem::path& out);

}  // namespace adequa::synthworld
