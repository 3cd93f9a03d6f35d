// adequa dataset synth | info
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "harness/cli/command.hpp"
#include "harness/cli/common.hpp"
#include "harness/data/dataset.hpp"
#include "harness/data/info.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/util/error.hpp"
#include "harness/util/outdir.hpp"

namespace adequa::cli {
namespace {

// --force replaces a dataset, never any other folder (issue 23): the folder must hold a rendered
// dataset's meta.json or open as a dataset.
bool is_dataset_folder(const std::filesystem::path& dir) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(dir / "meta.json", ec)) return true;
  try {
    open_dataset(dir.string());
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

void register_dataset(CLI::App& app) {
  CLI::App* ds = subcommand(app, "dataset", "Datasets: render synthetic worlds, inspect folders");
  ds->require_subcommand(1);
  {
    auto* c = ds->add_subcommand("synth", "Render a synthetic street world driven for several laps (stereo KITTI layout or panoramic)");
    struct Args {
      std::string kind = "stereo", lighting = "laps", route = "block", noise, out, seed = "1";
      int frames = 0, laps = 1, width = 0, height = 0;
      double speed = 0, rate = 10, sensor_noise = 1.0;
      bool force = false, json = false, quiet = false;
    };
    auto a = std::make_shared<Args>();
    c->add_option("--kind", a->kind, "stereo (KITTI layout) or panoramic (images/ + odometry.csv)")->capture_default_str();
    c->add_option("--frames", a->frames, "Number of frames (default: the default lap length at --speed)");
    c->add_option("--laps", a->laps, "Laps of the route (places are revisited from lap 2)")->capture_default_str();
    c->add_option("--seed", a->seed, "World and noise seed (same seed, same bytes)")->capture_default_str();
    c->add_option("--speed", a->speed, "Speed in m/s (default 8 stereo, 2 panoramic); the world is sized so that --laps take --frames");
    c->add_option("--lighting", a->lighting, "none, or laps: gain and gamma change from lap to lap")->capture_default_str();
    c->add_option("--route", a->route, "block (one city block) or figure8 (two blocks, shared middle road)")->capture_default_str();
    c->add_option("--width", a->width, "Image width (default 1241 stereo, 600 panoramic)");
    c->add_option("--height", a->height, "Image height (default 376 stereo, 150 panoramic)");
    c->add_option("--rate", a->rate, "Frame rate, Hz")->capture_default_str();
    c->add_option("--odometry-noise", a->noise,
                  "Panoramic wheel odometry errors: none, or SIGMA_V,SIGMA_OMEGA[,V_SCALE,OMEGA_BIAS] (default 0.05,0.01,0.02,0.005)");
    c->add_option("--sensor-noise", a->sensor_noise, "Image noise, grey levels (standard deviation)")->capture_default_str();
    c->add_option("--out", a->out, "Output folder (must not exist or be empty)")->required();
    c->add_flag("--force", a->force, "Replace an existing output folder");
    c->add_flag("--quiet", a->quiet, "No progress bar");
    c->add_flag("--json", a->json, "Print meta.json on standard output");
    c->callback([a, c] {
      // 0 stood for "the default" and a negative seed wrapped (issue 23): a flag that is given must
      // hold a value in its range.
      if (c->count("--frames") && a->frames < 1) throw InputError("--frames", std::to_string(a->frames), "a frame count >= 1 (leave --frames out for the lap length)");
      if (c->count("--width") && a->width < 1) throw InputError("--width", std::to_string(a->width), "an image width in [32, 8192]");
      if (c->count("--height") && a->height < 1) throw InputError("--height", std::to_string(a->height), "an image height in [16, 4096]");
      if (c->count("--speed") && !(a->speed > 0)) throw InputError("--speed", fmt::format("{}", a->speed), "a speed in (0, 100) m/s");
      if (!(a->rate > 0 && a->rate <= 1000)) throw InputError("--rate", fmt::format("{}", a->rate), "a frame rate in (0, 1000] Hz");
      if (!(a->sensor_noise >= 0 && a->sensor_noise <= 255)) throw InputError("--sensor-noise", fmt::format("{}", a->sensor_noise), "a standard deviation in [0, 255] grey levels");
      synthworld::SynthOptions o;
      o.kind = synthworld::parse_rig_kind(a->kind);
      o.frames = a->frames;
      o.laps = a->laps;
      o.seed = parse_seed("--seed", a->seed);
      if (a->speed != 0) o.speed = a->speed;
      o.lighting = a->lighting;
      o.route = synthworld::parse_route_kind(a->route);
      o.width = a->width;
      o.height = a->height;
      o.rate_hz = a->rate;
      if (!a->noise.empty()) o.odometry = synthworld::parse_odometry_noise(a->noise);
      o.sensor_noise = a->sensor_noise;
      o.force = a->force;
      o.progress = !a->quiet;
      const std::filesystem::path out = check_output_folder(a->out);
      std::error_code ec;
      if (a->force && std::filesystem::is_directory(out, ec) && !std::filesystem::is_empty(out, ec) && !is_dataset_folder(out))
        throw InputError("--out " + a->out, "a non-empty folder that is not a dataset (no meta.json, and it does not open as one)",
                         "a dataset folder for --force to replace, or a new or empty folder");
      json meta = synthworld::generate_dataset(o, out);
      if (a->json) {
        print_json(meta);
      } else {
        std::cout << "wrote " << a->out << ": " << meta["kind"].get<std::string>() << ", " << meta["frames"] << " frames, " << meta["laps"]
                  << " laps of " << meta["lap_length_m"].get<double>() << " m at " << meta["speed_mps"].get<double>() << " m/s, "
                  << meta["revisits"].size() << " revisit frames\n";
      }
    });
  }
  {
    auto* c = ds->add_subcommand("info", "Show what a dataset folder (KITTI, panoramic) or video holds");
    auto path = std::make_shared<std::string>();
    auto js = std::make_shared<bool>(false);
    c->add_option("PATH", *path, "Dataset folder or video file")->required();
    c->add_flag("--json", *js, "Machine-readable result");
    c->callback([path, js] {
      auto d = open_dataset(*path);
      json info = dataset_info(*d);
      if (*js) print_json(info);
      else std::cout << format_dataset_info(info);
    });
  }
}

}  // namespace
ADEQUA_COMMANDS(register_dataset);
}  // namespace adequa::cli
