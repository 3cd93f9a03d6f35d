#include "harness/data/synth/generate.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <Eigen/LU>
#include <cmath>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <sstream>

#include "harness/data/io.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/progress.hpp"
#include "harness/util/signal.hpp"

namespace adequa::synthworld {
namespace fs = std::filesystem;

namespace {
constexpr double kPi = 3.14159265358979323846;
double wrap_pi(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}
constexpr double kStereoHeight = 1.65, kPanoHeight = 1.5, kBaseline = 0.537;

void write_plain(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

// Removes the temporary folder unless released (an exception or interruption mid-way).
struct TempDirGuard {
  fs::path dir;
  bool keep = false;
  ~TempDirGuard() {
    if (!keep) {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  }
};
}  // namespace

RigKind parse_rig_kind(const std::string& s) {
  if (s == "stereo") return RigKind::Stereo;
  if (s == "panoramic") return RigKind::Panoramic;
  throw InputError("--kind", "\"" + s + "\"", "stereo or panoramic");
}

json OdometryNoise::to_json() const {
  return {{"sigma_v_mps", sigma_v}, {"sigma_omega_radps", sigma_omega}, {"v_scale_error", v_scale}, {"omega_bias_radps", omega_bias},
          {"model", "v_meas = v*(1+v_scale_error) + N(0,sigma_v); omega_meas = omega + omega_bias + N(0,sigma_omega)"}};
}

OdometryNoise parse_odometry_noise(const std::string& s) {
  OdometryNoise n;
  if (s == "none" || s == "0") return {0, 0, 0, 0};
  std::vector<double> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    char* end = nullptr;
    double x = std::strtod(tok.c_str(), &end);
    if (tok.empty() || end != tok.c_str() + tok.size() || !std::isfinite(x))
      throw InputError("--odometry-noise", "\"" + s + "\"", "none, or SIGMA_V,SIGMA_OMEGA[,V_SCALE,OMEGA_BIAS] (numbers)");
    v.push_back(x);
  }
  if (v.size() != 2 && v.size() != 4)
    throw InputError("--odometry-noise", fmt::format("{} numbers", v.size()), "2 or 4 numbers: SIGMA_V,SIGMA_OMEGA[,V_SCALE,OMEGA_BIAS]");
  if (v[0] < 0 || v[1] < 0) throw InputError("--odometry-noise", "a negative standard deviation", "sigmas >= 0");
  n.sigma_v = v[0];
  n.sigma_omega = v[1];
  if (v.size() == 4) {
    n.v_scale = v[2];
    n.omega_bias = v[3];
  }
  return n;
}

void SynthOptions::validate() const {
  if (frames < 0) throw InputError("--frames", std::to_string(frames), "a positive number of frames");
  if (laps < 1) throw InputError("--laps", std::to_string(laps), "at least 1 lap");
  if (speed && !(*speed > 0 && *speed < 100)) throw InputError("--speed", fmt::format("{}", *speed), "a speed in (0, 100) m/s");
  if (lighting != "none" && lighting != "laps") throw InputError("--lighting", "\"" + lighting + "\"", "none or laps");
  if (width < 0 || height < 0 || (width == 0) != (height == 0))
    throw InputError("--width/--height", fmt::format("{}x{}", width, height), "both given and positive");
  if (width > 0 && (width < 32 || height < 16 || width > 8192 || height > 4096))
    throw InputError("--width/--height", fmt::format("{}x{}", width, height), "an image between 32x16 and 8192x4096");
  if (!(rate_hz > 0)) throw InputError("--rate", fmt::format("{}", rate_hz), "a positive frame rate");
  if (frames > 0 && frames < 2 * laps) throw InputError("--frames", std::to_string(frames), fmt::format("at least 2 frames per lap ({} for {} laps)", 2 * laps, laps));
  if (sensor_noise < 0) throw InputError("--sensor-noise", fmt::format("{}", sensor_noise), "a standard deviation >= 0");
  if (first_frame < 0 || last_frame < 0 || (last_frame > 0 && last_frame < first_frame + 2))
    throw InputError("stretch", fmt::format("frames [{}, {})", first_frame, last_frame), "0 <= first frame and at least 2 frames");
}

WorldParams world_params_for(const SynthOptions& opt) {
  WorldParams p;
  p.seed = opt.seed;
  p.route = opt.route;
  double v = opt.speed.value_or(opt.kind == RigKind::Stereo ? 8.0 : 2.0);
  double dt = 1.0 / opt.rate_hz;
  if (opt.frames > 0) p.lap_length = opt.frames * v * dt / opt.laps;
  else p.lap_length = opt.kind == RigKind::Stereo ? 300 : 180;
  if (opt.kind == RigKind::Panoramic) {
    p.road_half_width = 4.5;  // narrower lanes: a campus or residential street
    p.lane_offset = 1.5;
    p.turn_radius = 5;
    p.min_block_side = 28;
  }
  return p;
}

Drive plan_drive(const World& w, const SynthOptions& opt) {
  Drive d;
  double L = w.route().length();
  double dt = 1.0 / opt.rate_hz;
  int frames = opt.frames;
  if (frames == 0) {
    double v = opt.speed.value_or(opt.kind == RigKind::Stereo ? 8.0 : 2.0);
    frames = std::max(2 * opt.laps, static_cast<int>(std::lround(opt.laps * L / (v * dt))));
  }
  // Exactly `laps` laps in `frames` frames: the speed is fitted to the route's real length.
  d.step = opt.laps * L / frames;
  d.speed = d.step / dt;
  Rng rng(hash64(opt.seed * 31 + 7));
  for (int k = 0; k < opt.laps; ++k) {
    double g = 1, gm = 1;
    if (opt.lighting == "laps" && k > 0) {
      g = rng.uniform(0.65, 1.25);
      gm = rng.uniform(0.8, 1.3);
    }
    d.lap_gain.push_back(g);
    d.lap_gamma.push_back(gm);
  }
  for (int i = 0; i < frames; ++i) {
    double s = w.start_s() + i * d.step;
    d.s.push_back(s);
    d.poses.push_back(w.route().pose(s));
    d.times.push_back(i * dt);
    d.lap.push_back(std::min(opt.laps - 1, static_cast<int>(std::floor(i * d.step / L + 1e-9))));
  }
  return d;
}

std::vector<Revisit> find_revisits(const Drive& d, double radius, double min_separation) {
  std::vector<Revisit> out;
  std::vector<int> first(d.poses.size());
  for (std::size_t f = 0; f < d.poses.size(); ++f) {
    first[f] = static_cast<int>(f);
    double best = radius;
    int bg = -1;
    for (std::size_t g = 0; g < f; ++g) {
      if (d.s[f] - d.s[g] < min_separation) break;  // s increases with the frame index
      double dist = std::hypot(d.poses[f].x - d.poses[g].x, d.poses[f].y - d.poses[g].y);
      if (dist < best && std::abs(wrap_pi(d.poses[f].yaw - d.poses[g].yaw)) < kPi / 3) {
        best = dist;
        bg = static_cast<int>(g);
      }
    }
    if (bg >= 0) {
      first[f] = first[static_cast<std::size_t>(bg)];
      double dist = std::hypot(d.poses[f].x - d.poses[static_cast<std::size_t>(first[f])].x, d.poses[f].y - d.poses[static_cast<std::size_t>(first[f])].y);
      out.push_back({static_cast<int>(f), first[f], dist});
    }
  }
  return out;
}

std::pair<CameraPose, CameraPose> stereo_cameras(const PlanarPose& v, double baseline, double height) {
  // Right of the heading: (sin yaw, −cos yaw).
  double rx = std::sin(v.yaw), ry = -std::cos(v.yaw);
  CameraPose l{v.x - rx * baseline / 2, v.y - ry * baseline / 2, height, v.yaw};
  CameraPose r{v.x + rx * baseline / 2, v.y + ry * baseline / 2, height, v.yaw};
  return {l, r};
}

namespace {

// Camera-to-world of a level KITTI camera (x right, y down, z forward) in the world frame.
Eigen::Matrix4d kitti_camera_to_world(const CameraPose& c) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  Eigen::Vector3d right(std::sin(c.yaw), -std::cos(c.yaw), 0), down(0, 0, -1), fwd(std::cos(c.yaw), std::sin(c.yaw), 0);
  T.block<3, 1>(0, 0) = right;
  T.block<3, 1>(0, 1) = down;
  T.block<3, 1>(0, 2) = fwd;
  T.block<3, 1>(0, 3) = Eigen::Vector3d(c.x, c.y, c.z);
  return T;
}

}  // namespace

json generate_dataset(const SynthOptions& opt, const fs::path& out) {
  opt.validate();
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec)) throw InputError(out.string(), "an existing file", "a folder to create");
    if (!fs::is_empty(out, ec) && !opt.force)
      throw InputError(out.string(), "an existing non-empty folder", "a new or empty folder (or --force to replace it)");
  }
  fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  ensure_writable_dir(parent);

  World world(world_params_for(opt));
  Drive drive = plan_drive(world, opt);
  const int first = opt.first_frame;
  if (opt.first_frame > 0 || opt.last_frame > 0) {
    const int n = static_cast<int>(drive.poses.size());
    const int last = opt.last_frame > 0 ? opt.last_frame : n;
    if (last > n) throw InputError("stretch", fmt::format("frames [{}, {})", first, last), fmt::format("frames of a {}-frame drive", n));
    auto cut = [&](auto& v) { v = std::vector(v.begin() + first, v.begin() + last); };
    cut(drive.poses);
    cut(drive.s);
    cut(drive.times);
    cut(drive.lap);
  }
  const int frames = static_cast<int>(drive.poses.size());
  const bool stereo = opt.kind == RigKind::Stereo;
  PinholeCamera pin;
  CylinderCamera cyl;
  if (opt.width > 0) {
    if (stereo) {
      // Keep KITTI's focal length and put the principal point at the same relative place.
      pin.cx = pin.cx * opt.width / 1241.0;
      pin.cy = pin.cy * opt.height / 376.0;
      pin.width = opt.width;
      pin.height = opt.height;
    } else {
      cyl.width = opt.width;
      cyl.height = opt.height;
    }
  }

  TempDirGuard tmp{parent / (out.filename().string() + ".partial." + std::to_string(::getpid()))};
  fs::remove_all(tmp.dir, ec);
  fs::create_directories(tmp.dir);
  if (stereo) {
    fs::create_directory(tmp.dir / "image_0");
    fs::create_directory(tmp.dir / "image_1");
  } else {
    fs::create_directory(tmp.dir / "images");
  }

  Progress progress(stereo ? "rendering stereo" : "rendering panoramas", static_cast<std::uint64_t>(frames), "frames", opt.progress);
  const int batch = std::max(2, 2 * cv::getNumThreads());
  for (int b0 = 0; b0 < frames; b0 += batch) {
    check_interrupt();
    int b1 = std::min(frames, b0 + batch);
    std::vector<std::string> png0(static_cast<std::size_t>(b1 - b0)), png1(png0.size());
    // Frames of a batch render in parallel (each image is a pure function of the frame index).
    cv::parallel_for_(cv::Range(b0, b1), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        RenderOptions ro;
        int lap = drive.lap[static_cast<std::size_t>(i)];
        ro.gain = drive.lap_gain[static_cast<std::size_t>(lap)];
        ro.gamma = drive.lap_gamma[static_cast<std::size_t>(lap)];
        ro.noise_sigma = opt.sensor_noise;
        const PlanarPose& v = drive.poses[static_cast<std::size_t>(i)];
        std::size_t k = static_cast<std::size_t>(i - b0);
        if (stereo) {
          auto [cl, cr] = stereo_cameras(v, kBaseline, kStereoHeight);
          ro.noise_seed = hash64(opt.seed * 1000003ULL + static_cast<std::uint64_t>(i + first) * 2);
          png0[k] = encode_png(render(world, pin, cl, ro));
          ro.noise_seed = hash64(opt.seed * 1000003ULL + static_cast<std::uint64_t>(i + first) * 2 + 1);
          png1[k] = encode_png(render(world, pin, cr, ro));
        } else {
          ro.noise_seed = hash64(opt.seed * 1000003ULL + static_cast<std::uint64_t>(i + first));
          png0[k] = encode_png(render(world, cyl, CameraPose{v.x, v.y, kPanoHeight, v.yaw}, ro));
        }
      }
    });
    for (int i = b0; i < b1; ++i) {
      std::string name = fmt::format("{:06d}.png", i);
      std::size_t k = static_cast<std::size_t>(i - b0);
      if (stereo) {
        write_plain(tmp.dir / "image_0" / name, png0[k]);
        write_plain(tmp.dir / "image_1" / name, png1[k]);
      } else {
        write_plain(tmp.dir / "images" / name, png0[k]);
      }
    }
    progress.set(static_cast<std::uint64_t>(b1));
  }
  progress.finish();

  std::string times;
  for (double t : drive.times) times += fmt::format("{:.6e}\n", t);
  const PlanarPose& p0 = drive.poses.front();
  if (stereo) {
    write_plain(tmp.dir / "calib.txt", format_kitti_calibration(make_stereo_calibration(pin.fx, pin.fy, pin.cx, pin.cy, kBaseline)));
    write_plain(tmp.dir / "times.txt", times);
    Eigen::Matrix4d T0inv = kitti_camera_to_world(stereo_cameras(p0, kBaseline, kStereoHeight).first).inverse();
    std::string poses;
    for (const auto& v : drive.poses) {
      Eigen::Matrix4d T = T0inv * kitti_camera_to_world(stereo_cameras(v, kBaseline, kStereoHeight).first);
      poses += format_kitti_pose(T.topRows<3>());
    }
    write_plain(tmp.dir / "poses.txt", poses);
  } else {
    // Ground truth in the start frame (the first row is 0, 0, 0), as the KITTI poses are.
    std::string gt = "frame,time,x,y,yaw\n", odo = "frame,time,v,omega\n";
    Rng noise(hash64(opt.seed * 613 + 3));
    double c0 = std::cos(p0.yaw), s0 = std::sin(p0.yaw), dt = 1.0 / opt.rate_hz;
    for (int i = 0; i < frames; ++i) {
      const PlanarPose& v = drive.poses[static_cast<std::size_t>(i)];
      double dx = v.x - p0.x, dy = v.y - p0.y;
      gt += fmt::format("{},{:.6f},{:.17g},{:.17g},{:.17g}\n", i, drive.times[static_cast<std::size_t>(i)], c0 * dx + s0 * dy, -s0 * dx + c0 * dy,
                        wrap_pi(v.yaw - p0.yaw));
      double vel = 0, om = 0;
      if (i > 0) {
        const PlanarPose& u = drive.poses[static_cast<std::size_t>(i - 1)];
        // Velocities over the interval: chord length and heading change (integrate with the
        // mid-interval heading to recover the ground truth exactly on straights and arcs).
        vel = std::hypot(v.x - u.x, v.y - u.y) / dt;
        om = (v.yaw - u.yaw) / dt;
        vel = vel * (1 + opt.odometry.v_scale) + opt.odometry.sigma_v * noise.gaussian();
        om = om + opt.odometry.omega_bias + opt.odometry.sigma_omega * noise.gaussian();
      }
      odo += fmt::format("{},{:.6f},{:.17g},{:.17g}\n", i, drive.times[static_cast<std::size_t>(i)], vel, om);
    }
    write_plain(tmp.dir / "groundtruth.csv", gt);
    write_plain(tmp.dir / "odometry.csv", odo);
  }

  double radius = std::max(1.5, 0.75 * drive.step);  // lap-2 frames lie within step/2 of a lap-1 frame
  double min_sep = std::min(30.0, 0.3 * world.route().length());
  json revisits = json::array();
  for (const auto& r : find_revisits(drive, radius, min_sep))
    revisits.push_back({{"frame", r.frame}, {"first_visit_frame", r.first_visit_frame}, {"distance_m", r.distance}});
  json lighting = json::array();
  for (std::size_t k = 0; k < drive.lap_gain.size(); ++k) lighting.push_back({{"lap", k + 1}, {"gain", drive.lap_gain[k]}, {"gamma", drive.lap_gamma[k]}});
  json rig;
  if (stereo) {
    rig = {{"camera", "pinhole stereo, rectified, level"}, {"width", pin.width}, {"height", pin.height}, {"fx", pin.fx}, {"fy", pin.fy},
           {"cx", pin.cx}, {"cy", pin.cy}, {"baseline_m", kBaseline}, {"camera_height_m", kStereoHeight},
           {"poses", "poses.txt: left camera to world, world = left camera frame at frame 0 (KITTI)"}};
  } else {
    rig = {{"camera", "cylindrical panorama, level"}, {"width", cyl.width}, {"height", cyl.height}, {"f", cyl.f()}, {"cy", cyl.cy()},
           {"camera_height_m", kPanoHeight},
           {"column_azimuth", "column u looks at yaw + pi - 2*pi*(u+0.5)/width (middle column forward, azimuth decreasing to the right)"},
           {"row_elevation", "row v sees slope (cy - v)/f"},
           {"odometry", "v, omega: chord length / dt and heading change / dt over the interval from the previous frame"},
           {"odometry_noise", opt.odometry.to_json()},
           {"groundtruth", "x, y, yaw in the frame of the vehicle at frame 0"}};
  }
  json meta = {{"format", "adequa.dataset/1"},
               {"kind", stereo ? "stereo" : "panoramic"},
               {"seed", opt.seed},
               {"world", world.to_json()},
               {"rig", rig},
               {"laps", opt.laps},
               {"frames", frames},
               {"first_frame_of_drive", first},
               {"frames_per_lap", static_cast<double>(frames) / opt.laps},
               {"rate_hz", opt.rate_hz},
               {"speed_mps", drive.speed},
               {"step_m", drive.step},
               {"lap_length_m", world.route().length()},
               {"path_length_m", drive.step * (frames - 1)},
               {"lighting", {{"mode", opt.lighting}, {"laps", lighting}}},
               {"sensor_noise_grey_levels", opt.sensor_noise},
               {"start_pose_world", {{"x", p0.x}, {"y", p0.y}, {"yaw", p0.yaw}}},
               {"revisit_rule", fmt::format("nearest frame within {:.2f} m and 60 deg heading, at least {:.1f} m of path earlier; listed as its first visit", radius, min_sep)},
               {"revisits", revisits},
               {"generator", "adequa dataset synth"}};
  write_plain(tmp.dir / "meta.json", dump_pretty(meta));

  check_interrupt();
  if (fs::exists(out, ec)) fs::remove_all(out);
  fs::rename(tmp.dir, out);
  tmp.keep = true;
  return meta;
}

}  // namespace adequa::synthworld
