#pragma once
// The executor emits events; observers measure. Adding a measurement never touches the
// scheduling loop. on_block_begin/end are called on the thread that runs the block (callgrind's
// collection toggle depends on it); in the async model several threads call an observer at once,
// so observers lock what they share. on_block_begin goes to observers in the order they were
// added, on_block_end in the reverse order (observers nest around the block).
#include <cstdint>
#include <string>

#include "harness/graph/graph.hpp"
#include "harness/units/unit.hpp"

namespace adequa {

struct BlockEvent {
  int run;
  std::int64_t frame;
  const BlockSpec* block;
  const Unit* unit;
  std::int64_t start_ns, end_ns;  // host clock, ns since the executor started; end_ns = 0 at begin
  std::int64_t device_ns;         // device time reported by the block, -1 when none
  bool warmup;                    // frame inside --warmup: not for statistics
};

struct TransferEvent {
  int run;
  std::int64_t frame;
  const EdgeSpec* edge;           // the first edge the copy serves
  std::string from_space, to_space;
  std::uint64_t bytes;            // bytes actually copied
  std::int64_t start_ns, end_ns;
  bool warmup;
  std::string label() const { return "xfer:" + from_space + "->" + to_space + ":" + edge->from + "." + edge->port; }
};

struct RunInfo {
  int run;
  std::int64_t frames_planned;
  std::int64_t frames_done;
  bool complete;  // false when interrupted or failed
};

class Observer {
 public:
  virtual ~Observer() = default;
  virtual void on_run_begin(int /*run*/) {}
  virtual void on_run_end(const RunInfo&) {}
  virtual void on_block_begin(const BlockEvent&) {}
  virtual void on_block_end(const BlockEvent&) {}
  virtual void on_transfer_end(const TransferEvent&) {}
  virtual void on_frame_end(int /*run*/, std::int64_t /*frame*/) {}
};

}  // namespace adequa
