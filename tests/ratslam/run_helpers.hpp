#pragma once
// Runs the RatSLAM algorithm through the harness executor (sync model) for the tests.
#include <filesystem>
#include <memory>

#include "algorithms/ratslam/algorithm.hpp"
#include "harness/exec/executor.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"

namespace adequa::ratslam::testing {

struct RunOutput {
  RunRecord record;
  json summary;
};

inline RunOutput run_ratslam(std::shared_ptr<const Dataset> ds, const std::string& preset, const std::string& compat,
                             const std::string& mode, std::int64_t frames = -1, const std::filesystem::path& out = {},
                             const json& overrides = json::object()) {
  RatSlamAlgorithm algo(load_config(preset, compat, overrides), ds);
  Platform p = Platform::local_default(false);
  Mapping m = mode_mapping(mode, algo.graph(), p);
  Executor ex(algo.graph(), p, m, [&](const BlockSpec& b, Unit& u) { return algo.make_block(b, u); });
  ex.before_run = [&](int r) { algo.begin_run(r); };
  ex.after_run = [&](const RunInfo& i) {
    if (!out.empty()) algo.end_run(i.run, out, i.complete);
  };
  ExecOptions eo;
  eo.frames = frames < 0 ? std::int64_t(ds->size()) : frames;
  eo.progress = false;
  ex.execute(eo);
  return {algo.record(), algo.summary()};
}

}  // namespace adequa::ratslam::testing
