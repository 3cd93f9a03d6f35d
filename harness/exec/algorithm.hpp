#pragma once
// An algorithm as the harness runs it: a Graph, a factory of block implementations per unit
// kind, the number of frames its input offers, and the outputs it writes after a run.
// Algorithms register by name (`adequa graph show --algorithm NAME`, `adequa run --algorithm`).
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "harness/exec/block.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"

namespace adequa {

struct AlgorithmOptions {
  std::string preset;   // preset name or JSON file ("" = the algorithm's default)
  std::string dataset;  // dataset folder ("" = the algorithm's embedded default, if any)
  std::string compat;   // behaviour variant (e.g. "openratslam")
  json extra = json::object();  // algorithm-specific options
  // The caller needs only graph() (`graph show`): an algorithm may then do without a dataset and
  // size its edges for a nominal input, saying so in the graph's name.
  bool graph_only = false;
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  virtual const Graph& graph() const = 0;
  // Frames the input offers (-1: unbounded, e.g. a synthetic workload).
  virtual std::int64_t frames_available() const = 0;
  // Called before each run: reset state shared by the blocks (the dataset cursor, the map).
  virtual void begin_run(int /*run*/) {}
  // A fresh implementation of `block` for a unit of kind unit.kind().
  virtual std::unique_ptr<BlockImpl> make_block(const BlockSpec& block, Unit& unit) = 0;
  // After each run: write outputs (trajectories, maps) into out; `complete` is false when the
  // run was interrupted. Called for every run; the algorithm decides what to keep.
  virtual void end_run(int /*run*/, const std::filesystem::path& /*out*/, bool /*complete*/) {}
  // Counts and metrics for summary.json (keys such as templates, experiences, loop_closures).
  virtual json summary() const { return json::object(); }
  // The paper's CPU+accelerator mapping on this platform (--mode accel); nullopt when none.
  virtual std::optional<Mapping> accel_mapping(const Platform&) const { return std::nullopt; }
};

struct AlgorithmInfo {
  std::string name, description;
  std::function<std::unique_ptr<Algorithm>(const AlgorithmOptions&)> create;
};

class AlgorithmRegistry {
 public:
  static AlgorithmRegistry& instance();
  void add(AlgorithmInfo info);
  const AlgorithmInfo& get(const std::string& name) const;  // InputError listing the names
  std::vector<std::string> names() const;

 private:
  std::map<std::string, AlgorithmInfo> algos_;
};

}  // namespace adequa
