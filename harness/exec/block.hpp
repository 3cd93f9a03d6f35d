#pragma once
// What a block implementation sees. A block is written once per unit kind; it reads its inputs
// and writes its outputs through a BlockContext and never asks where it runs (the Mapping decides;
// the executor moves data between memory spaces). State that lives from frame to frame is kept
// inside the BlockImpl object; a fresh object is made for every run.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "harness/graph/graph.hpp"
#include "harness/units/unit.hpp"

namespace adequa {

class BlockContext {
 public:
  int run() const { return run_; }
  std::int64_t frame() const { return frame_; }
  Unit& unit() { return *unit_; }
  ThreadPool* pool() { return unit_->pool(); }
  const BlockSpec& spec() const { return *spec_; }

  bool has_input(std::string_view port) const;
  // The buffer on an input port, in this unit's memory space. An input on an edge with a delay
  // is empty (bytes == 0) for the first frames of a run.
  const Buffer& input(std::string_view port) const;
  template <class T>
  std::span<const T> input_as(std::string_view port) const {
    return input(port).view<T>();
  }
  // The buffer of an output port, allocated in this unit's memory space with `bytes` valid bytes
  // (the actual size this frame; the graph declares the nominal size).
  Buffer& output(std::string_view port, std::size_t bytes);
  template <class T>
  std::span<T> output_as(std::string_view port, std::size_t count) {
    return output(port, count * sizeof(T)).view_mut<T>();
  }
  template <class T>
  void write_output(std::string_view port, std::span<const T> data) {
    Buffer& b = output(port, data.size_bytes());
    if (!data.empty()) std::memcpy(b.host.data(), data.data(), data.size_bytes());
  }
  // Time the block spent on its device (e.g. from OpenCL profiling events), recorded beside the
  // host wall time.
  void report_device_ns(std::int64_t ns) { device_ns_ = ns; }

  // Executor side.
  struct Port {
    std::string_view name;
    Buffer* buffer;
  };
  BlockContext(const BlockSpec* spec, Unit* unit) : spec_(spec), unit_(unit) {}
  void bind(int run, std::int64_t frame) {
    run_ = run;
    frame_ = frame;
    device_ns_ = -1;
  }
  std::vector<Port>& inputs() { return inputs_; }
  std::vector<Port>& outputs() { return outputs_; }
  std::int64_t device_ns() const { return device_ns_; }

 private:
  const BlockSpec* spec_;
  Unit* unit_;
  int run_ = 0;
  std::int64_t frame_ = 0;
  std::int64_t device_ns_ = -1;
  std::vector<Port> inputs_, outputs_;
};

class BlockImpl {
 public:
  virtual ~BlockImpl() = default;
  // Called once per run before the first frame, on the thread that will run the block.
  virtual void prepare(BlockContext&) {}
  virtual void process(BlockContext& ctx) = 0;
};

}  // namespace adequa
