#pragma once
// Processing units. A Unit is where a block runs: the host thread (`cpu`), a pool of worker
// threads (`cpu_pool`), an accelerator (`opencl`, registered by its own module). Each unit reads
// one memory space. Units are made from a Platform by the UnitRegistry, so a new kind slots in
// without touching the executor.
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "harness/model/platform.hpp"
#include "harness/units/buffer.hpp"
#include "harness/units/thread_pool.hpp"

namespace adequa {

class Unit {
 public:
  Unit(UnitSpec spec, std::shared_ptr<MemorySpace> memory) : spec_(std::move(spec)), memory_(std::move(memory)) {}
  virtual ~Unit() = default;
  const UnitSpec& spec() const { return spec_; }
  const std::string& id() const { return spec_.id; }
  const std::string& kind() const { return spec_.kind; }
  MemorySpace& memory() { return *memory_; }
  const std::shared_ptr<MemorySpace>& memory_ptr() const { return memory_; }
  // Worker threads for data-parallel implementations (cpu_pool); nullptr for other units.
  virtual ThreadPool* pool() { return nullptr; }
  // Waits until work queued on the unit is done (accelerators); no-op on the CPU.
  virtual void synchronize() {}
  // What the unit wants in summary.json (device name, kernel build times); empty for the CPU.
  virtual json describe() const { return json::object(); }

 private:
  UnitSpec spec_;
  std::shared_ptr<MemorySpace> memory_;
};

class CpuPoolUnit final : public Unit {
 public:
  CpuPoolUnit(UnitSpec spec, std::shared_ptr<MemorySpace> memory)
      : Unit(spec, std::move(memory)), pool_(spec.threads) {}
  ThreadPool* pool() override { return &pool_; }

 private:
  ThreadPool pool_;
};

// Makes units by kind. A kind's factory receives the unit spec and the memory space the unit
// reads; a kind whose memory is not host memory also provides a factory for that space.
class UnitRegistry {
 public:
  using UnitFactory = std::function<std::unique_ptr<Unit>(const UnitSpec&, std::shared_ptr<MemorySpace>)>;
  using SpaceFactory = std::function<std::shared_ptr<MemorySpace>(const UnitSpec&)>;

  static UnitRegistry& instance();  // with cpu and cpu_pool registered
  void add(const std::string& kind, UnitFactory unit, SpaceFactory space = nullptr);
  bool has(const std::string& kind) const;
  std::vector<std::string> kinds() const;

  // The units of the platform (only those named in `only`, when given), with memory spaces
  // shared by name. Units that are not made cost nothing: an idle accelerator is not opened.
  std::vector<std::unique_ptr<Unit>> make_units(const Platform& p, const std::set<std::string>* only = nullptr) const;

 private:
  struct Entry {
    UnitFactory unit;
    SpaceFactory space;
  };
  std::map<std::string, Entry> entries_;
};

}  // namespace adequa
