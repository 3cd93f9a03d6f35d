#pragma once
// RatSLAM as an Adequa Algorithm: the graph of blocks.hpp over a panoramic Dataset, the run's
// outputs (experience_map.json, trajectories, a top-view plot) and its summary counts and errors.
#include <filesystem>
#include <memory>

#include "algorithms/ratslam/blocks.hpp"
#include "algorithms/ratslam/params.hpp"
#include "harness/data/dataset.hpp"
#include "harness/exec/algorithm.hpp"

namespace adequa::ratslam {

class RatSlamAlgorithm final : public Algorithm {
 public:
  // dataset may be null (graph inspection only); InputError when the dataset cannot feed the
  // preset (no odometry for odometry_source "dataset", a crop outside the images...).
  RatSlamAlgorithm(Config config, std::shared_ptr<const Dataset> dataset);

  const Graph& graph() const override { return graph_; }
  std::int64_t frames_available() const override { return dataset_ ? std::int64_t(dataset_->size()) : 0; }
  void begin_run(int run) override;
  std::unique_ptr<BlockImpl> make_block(const BlockSpec& block, Unit& unit) override;
  void end_run(int run, const std::filesystem::path& out, bool complete) override;
  json summary() const override;
  // --mode accel: the paper's Fig. 6 mapping — FB1, FB2, FB3 and FB5 on the platform's first
  // opencl unit, the rest (Source, VO, FB4, Sink) on its first cpu; nullopt without both.
  std::optional<Mapping> accel_mapping(const Platform& p) const override;

  const Config& config() const { return config_; }
  // The record of the last complete run (or of the run in progress when none completed yet).
  const RunRecord& record() const;
  // templates, experiences, links, loop_closures, frames, goals, and with ground truth
  // map_error_m and odometry_error_m (RMSE after a 2-D similarity alignment).
  json metrics(const RunRecord& r) const;
  void write_outputs(const RunRecord& r, const std::filesystem::path& out) const;

 private:
  Config config_;
  std::shared_ptr<const Dataset> dataset_;
  Graph graph_;
  std::shared_ptr<RunRecord> current_, last_complete_;
};

// The registry's factory: preset and compat from the options, the extra object as preset
// overrides (strictly checked).
std::unique_ptr<Algorithm> make_ratslam(const AlgorithmOptions& options, std::shared_ptr<const Dataset> dataset);

}  // namespace adequa::ratslam
