// Registers RatSLAM as algorithm "ratslam" (FB1–FB5 + VO over a panoramic dataset) and adds
// `adequa ratslam presets` and `adequa ratslam preset NAME|FILE` to list and check presets.
#include <cstdio>

#include "algorithms/ratslam/algorithm.hpp"
#include "harness/cli/command.hpp"
#include "harness/data/dataset.hpp"
#include "harness/exec/algorithm.hpp"

namespace {
const bool registered = [] {
  adequa::AlgorithmRegistry::instance().add(
      {"ratslam", "RatSLAM (OpenRatSLAM semantics) as blocks FB1-FB5 (+ VO); --preset new_college|st_lucia|irat|FILE, --compat openratslam",
       [](const adequa::AlgorithmOptions& o) -> std::unique_ptr<adequa::Algorithm> {
         std::shared_ptr<const adequa::Dataset> ds;
         if (!o.dataset.empty()) ds = adequa::open_dataset(o.dataset);
         return adequa::ratslam::make_ratslam(o, std::move(ds));
       }});
  return true;
}();
}  // namespace

namespace adequa::cli {
namespace {

void register_ratslam(CLI::App& app) {
  CLI::App* rs = subcommand(app, "ratslam", "RatSLAM presets");
  rs->require_subcommand(1);
  {
    auto* c = rs->add_subcommand("presets", "List the presets shipped with Adequa");
    auto as_json = std::make_shared<bool>(false);
    c->add_flag("--json", *as_json, "Machine-readable output");
    c->callback([as_json] {
      auto names = ratslam::preset_names();
      if (*as_json) {
        print_json(json(names));
        return;
      }
      for (const auto& n : names) {
        ratslam::Config cfg = ratslam::load_config(n, "");
        std::printf("%-12s %s\n", n.c_str(), cfg.description.c_str());
      }
    });
  }
  {
    auto* c = rs->add_subcommand("preset", "Validate a preset (name or JSON file) and print its parameters");
    auto name = std::make_shared<std::string>();
    auto compat = std::make_shared<std::string>();
    auto as_json = std::make_shared<bool>(false);
    c->add_option("preset", *name, "Preset name or JSON file")->required();
    c->add_option("--compat", *compat, "Behaviour variant (openratslam)");
    c->add_flag("--json", *as_json, "Machine-readable output");
    c->callback([name, compat, as_json] {
      ratslam::Config cfg = ratslam::load_config(*name, *compat);
      json j = ratslam::config_to_json(cfg);
      j["behaviour"] = cfg.behaviour.compat ? "openratslam" : "fixed";
      if (*as_json) {
        print_json(j);
        return;
      }
      std::printf("preset %s (%s): valid, behaviour %s\n", cfg.name.c_str(), cfg.source.c_str(), cfg.behaviour.compat ? "openratslam" : "fixed");
      for (auto it = j.begin(); it != j.end(); ++it)
        if (it.key() != "format" && it.key() != "name" && it.key() != "description" && it.key() != "behaviour")
          std::printf("  %-34s %s\n", it.key().c_str(), it.value().dump().c_str());
    });
  }
}

}  // namespace
ADEQUA_COMMANDS(register_ratslam);
}  // namespace adequa::cli
