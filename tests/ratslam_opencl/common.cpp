#include "common.hpp"

#include <unistd.h>

#include <mutex>

#include "harness/data/synth/generate.hpp"

namespace adequa::ratslam::testing {

std::shared_ptr<const Dataset> small_panoramic_dataset() {
  static std::once_flag once;
  static std::shared_ptr<const Dataset> ds;
  std::call_once(once, [] {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / ("adequa-ratslam-opencl-" + std::to_string(::getpid()));
    synthworld::SynthOptions o;
    o.kind = synthworld::RigKind::Panoramic;
    o.frames = 180;
    o.laps = 2;
    o.width = 240;
    o.height = 50;
    o.seed = 3;
    o.progress = false;
    o.force = true;
    synthworld::generate_dataset(o, dir);
    ds = open_dataset(dir.string());
    // The readers load frames lazily from the folder: it stays until the process ends.
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / ("adequa-ratslam-opencl-" + std::to_string(::getpid())), ec);
    });
  });
  return ds;
}

Config small_config(const json& extra) {
  json o = {{"exp_loops", 20}};
  for (auto& [k, v] : extra.items()) o[k] = v;
  return load_config("new_college", "", o);
}

}  // namespace adequa::ratslam::testing
