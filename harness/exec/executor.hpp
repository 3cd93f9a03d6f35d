#pragma once
// The executor: runs a Graph frame after frame under a Mapping (block -> unit of a Platform).
//   sync  — one host thread runs a frame's blocks in topological order and waits for each (the
//           paper's model);
//   async — one worker per unit; a block starts when its inputs are ready; up to `depth` frames
//           in flight.
// Every buffer lives in a memory space; an edge whose ends sit in different spaces is a transfer,
// executed once per (producing block and port, destination space) and reported to observers.
// Observers do all the measuring; the loop only emits events.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "harness/exec/block.hpp"
#include "harness/exec/observer.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"

namespace adequa {

struct ExecOptions {
  std::string model = "sync";  // "sync" or "async"
  int runs = 1;
  std::int64_t frames = 100;   // measured frames per run
  std::int64_t warmup = 0;     // frames run before the measured ones, in every run
  int depth = 2;               // async: frames in flight
  int first_run = 0;           // --resume: runs before this one were completed earlier
  bool progress = true;        // progress bar on a terminal
  std::string label = "run";   // progress bar label

  void validate() const;  // InputError naming the option
};

struct ExecOutcome {
  std::vector<RunInfo> runs;
  bool interrupted = false;
};

// The executor runs every block wholly on one unit: it cannot divide a block's work between units.
// A mapping whose "split" gives a block to more than one unit (or to a unit other than its
// assignment) is refused with an InputError naming `where`, the block and the split.
void require_executable(const Mapping& mapping, const std::string& where);

class Executor {
 public:
  using BlockFactory = std::function<std::unique_ptr<BlockImpl>(const BlockSpec&, Unit&)>;

  // Validates the mapping against graph and platform and makes the units.
  Executor(const Graph& graph, const Platform& platform, const Mapping& mapping, BlockFactory factory);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  void add_observer(Observer* o) { observers_.push_back(o); }
  // Called before a run's blocks are made, and after the run (complete or not).
  std::function<void(int run)> before_run;
  std::function<void(const RunInfo&)> after_run;

  // Runs options.runs runs. An interrupt (SIGINT/SIGTERM) stops the current run between frames:
  // it is reported with complete = false and no further run starts.
  ExecOutcome execute(const ExecOptions& options);

  const Graph& graph() const { return graph_; }
  Unit& unit_of(std::size_t block) { return *block_unit_[block]; }
  const std::vector<std::unique_ptr<Unit>>& units() const { return units_; }

 private:
  struct Impl;
  friend struct Impl;
  const Graph& graph_;
  const Platform& platform_;
  Mapping mapping_;
  BlockFactory factory_;
  std::vector<std::unique_ptr<Unit>> units_;
  std::vector<Unit*> block_unit_;
  std::vector<Observer*> observers_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace adequa
