#pragma once
// The `opencl` unit: an OpenCL device with its own memory space (buffers stay on the device
// between frames), an in-order command queue with profiling, kernels built once per program and
// cached, and device time collected from profiling events. Runs on any OpenCL 1.2 runtime: a
// GPU driver, or POCL on the CPU (what every development and CI machine here has).
// Device selection (platform file, unit "device"): {"platform": index or name substring,
// "device": index or name substring}; default platform 0, device 0.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include "harness/units/unit.hpp"
#include "harness/util/json.hpp"

namespace adequa::ocl {

struct DeviceInfo {
  int platform = 0, device = 0;
  std::string platform_name, platform_version, device_name, vendor, version, driver_version, type;
  std::uint64_t global_mem_bytes = 0;
  std::size_t max_work_group = 0;
  unsigned compute_units = 0;
  json to_json() const;
};

// Every device of every platform; empty when no OpenCL runtime (ICD) is installed.
std::vector<DeviceInfo> list_devices();
const char* error_name(cl_int err);
// Throws std::runtime_error "what: CL_ERROR_NAME" when err != CL_SUCCESS.
void check(cl_int err, const char* what);

// A context and profiling queue on one device; shared by the unit and its memory space.
class Device {
 public:
  explicit Device(const json& selection, const std::string& unit_id);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  cl_context context() const { return ctx_; }
  cl_command_queue queue() const { return queue_; }
  cl_device_id id() const { return dev_; }
  const DeviceInfo& info() const { return info_; }

 private:
  cl_context ctx_ = nullptr;
  cl_command_queue queue_ = nullptr;
  cl_device_id dev_ = nullptr;
  DeviceInfo info_;
};

// Buffer::device holds a cl_mem (released with the buffer); Buffer::device_capacity its size.
cl_mem mem(const Buffer& b);

class DeviceMemory final : public MemorySpace {
 public:
  DeviceMemory(std::string name, std::shared_ptr<Device> dev) : name_(std::move(name)), dev_(std::move(dev)) {}
  const std::string& name() const override { return name_; }
  bool is_host() const override { return false; }
  void allocate(Buffer& b, std::size_t bytes) override;
  void copy_to_host(const Buffer& src, Buffer& dst) override;
  void copy_from_host(const Buffer& src, Buffer& dst) override;
  const std::shared_ptr<Device>& device() const { return dev_; }

 private:
  std::string name_;
  std::shared_ptr<Device> dev_;
};

class OpenClUnit final : public Unit {
 public:
  OpenClUnit(UnitSpec spec, std::shared_ptr<MemorySpace> memory);
  ~OpenClUnit() override;
  Device& device() { return *dev_; }
  cl_context context() { return dev_->context(); }
  cl_command_queue queue() { return dev_->queue(); }

  // The program for `source`, built on first use with `options` (build time recorded under
  // `name`); later calls return the cached program. Build errors carry the build log.
  cl_program program(const std::string& name, const std::string& source, const std::string& options = "");
  cl_kernel kernel(const std::string& program_name, const std::string& kernel_name);

  // Enqueues a kernel (1-D or 2-D; local may be 0 for the runtime's choice) and keeps its event
  // for device timing.
  void enqueue(cl_kernel k, std::size_t global, std::size_t local = 0);
  void enqueue2d(cl_kernel k, std::size_t gx, std::size_t gy, std::size_t lx = 0, std::size_t ly = 0);
  // Waits for the queue and returns the device time (ns) of the kernels enqueued since the last
  // call, from their profiling events.
  std::int64_t finish_and_collect_ns();
  void synchronize() override;

  // Build times and device description, for summary.json.
  json describe() const override;

 private:
  std::shared_ptr<Device> dev_;
  std::map<std::string, cl_program> programs_;
  std::map<std::pair<std::string, std::string>, cl_kernel> kernels_;
  std::vector<cl_event> pending_;
  json builds_ = json::array();
};

// Sets kernel arguments in order: cl_mem, scalars (by value).
template <class... Args>
void set_args(cl_kernel k, const Args&... args) {
  cl_uint i = 0;
  (check(clSetKernelArg(k, i++, sizeof(Args), &args), "clSetKernelArg"), ...);
}

// Registers the kind with the UnitRegistry (called by UnitRegistry::instance()).
void register_unit_kind(UnitRegistry& r);

}  // namespace adequa::ocl
