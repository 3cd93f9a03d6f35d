// adequa units — the unit kinds of this build and the OpenCL devices of this machine.
// adequa calibrate — measure this machine's links and write a platform file.
#include <cstdio>

#include "harness/cli/command.hpp"
#include "harness/units/calibrate.hpp"
#include "harness/units/unit.hpp"
#include "harness/util/progress.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#include "harness/util/outdir.hpp"
#endif

namespace adequa::cli {
namespace {

json device_selection(const std::string& platform, const std::string& device) {
  json sel = json::object();
  auto parse = [](const std::string& s) -> json {
    if (!s.empty() && s.find_first_not_of("0123456789") == std::string::npos) return std::stoi(s);
    return s;
  };
  if (!platform.empty()) sel["platform"] = parse(platform);
  if (!device.empty()) sel["device"] = parse(device);
  return sel;
}

void register_units(CLI::App& app) {
  {
    auto* c = app.add_subcommand("units", "List the unit kinds of this build and the OpenCL devices found");
    auto js = std::make_shared<bool>(false);
    c->add_flag("--json", *js, "Machine-readable output");
    c->callback([js] {
      json j;
      j["kinds"] = UnitRegistry::instance().kinds();
      j["opencl_devices"] = json::array();
#ifdef ADEQUA_HAVE_OPENCL
      for (const auto& d : ocl::list_devices()) j["opencl_devices"].push_back(d.to_json());
#endif
      if (*js) {
        print_json(j);
        return;
      }
      std::printf("unit kinds in this build:");
      for (const auto& k : j["kinds"]) std::printf(" %s", k.get<std::string>().c_str());
      std::printf("\nOpenCL devices (select in a platform file: \"device\": {\"platform\": P, \"device\": D}):\n");
      if (j["opencl_devices"].empty()) std::printf("  none (install a GPU driver's OpenCL ICD, or pocl-opencl-icd for the CPU)\n");
      for (const auto& d : j["opencl_devices"])
        std::printf("  platform %d \"%s\", device %d \"%s\" (%s, %u compute units, %.1f GiB, %s)\n", d["platform"].get<int>(),
                    d["platform_name"].get<std::string>().c_str(), d["device"].get<int>(), d["device_name"].get<std::string>().c_str(),
                    d["type"].get<std::string>().c_str(), d["compute_units"].get<unsigned>(),
                    double(d["global_mem_bytes"].get<std::uint64_t>()) / double(1ULL << 30), d["version"].get<std::string>().c_str());
    });
  }
  {
    auto* c = app.add_subcommand("calibrate", "Measure host<->device links and kernel launch overhead; write a platform file");
    auto out = std::make_shared<std::string>("scenarios/local.json");
    auto plat = std::make_shared<std::string>(), dev = std::make_shared<std::string>();
    auto repeats = std::make_shared<int>(9);
    auto max_mib = std::make_shared<int>(64);
    auto js = std::make_shared<bool>(false);
    c->add_option("--out", *out, "Platform file to write")->capture_default_str();
    c->add_option("--opencl-platform", *plat, "OpenCL platform: index or name substring");
    c->add_option("--opencl-device", *dev, "OpenCL device: index or name substring");
    c->add_option("--repeats", *repeats, "Measurements per size (median kept)")->check(CLI::Range(1, 1000));
    c->add_option("--max-mib", *max_mib, "Largest copy, MiB")->check(CLI::Range(1, 4096));
    c->add_flag("--json", *js, "Print the platform file on standard output");
    c->callback([=] {
      *out = check_output_file(*out).string();
      CalibrationOptions o;
      o.device = device_selection(*plat, *dev);
      o.repeats = *repeats;
      o.max_bytes = std::size_t(*max_mib) << 20;
      bool tty = Progress::stderr_is_tty();
      o.on_step = [tty](const std::string& s) {
        if (tty) std::fprintf(stderr, "\rcalibrate: %-40s", s.c_str());
      };
      Platform p = calibrate_local(o);
      if (tty) std::fprintf(stderr, "\n");
      std::filesystem::path path(*out);
      if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
      p.save(*out);
      if (*js) {
        print_json(p.to_json());
        return;
      }
      std::printf("wrote %s\n", out->c_str());
      for (const auto& l : p.links)
        std::printf("  link %s -> %s: latency %.2f us, bandwidth %.3f GB/s\n", l.from.c_str(), l.to.c_str(), l.latency_us, l.bandwidth_gbps);
      const json& cal = p.extra["calibration"];
      if (cal.contains("kernel_launch_us"))
        std::printf("  kernel launch: %.1f us wall, %.1f us device\n", cal["kernel_launch_us"]["wall_median"].get<double>(),
                    cal["kernel_launch_us"]["device_median"].get<double>());
      if (cal.contains("note")) std::printf("  %s\n", cal["note"].get<std::string>().c_str());
    });
  }
}

}  // namespace
ADEQUA_COMMANDS(register_units);
}  // namespace adequa::cli
