#include "harness/units/opencl.hpp"

#include <chrono>
#include <cstring>

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa::ocl {

const char* error_name(cl_int e) {
  switch (e) {
#define C(x) \
  case x: return #x;
    C(CL_SUCCESS) C(CL_DEVICE_NOT_FOUND) C(CL_DEVICE_NOT_AVAILABLE) C(CL_COMPILER_NOT_AVAILABLE) C(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    C(CL_OUT_OF_RESOURCES) C(CL_OUT_OF_HOST_MEMORY) C(CL_PROFILING_INFO_NOT_AVAILABLE) C(CL_BUILD_PROGRAM_FAILURE)
    C(CL_INVALID_VALUE) C(CL_INVALID_PLATFORM) C(CL_INVALID_DEVICE) C(CL_INVALID_CONTEXT) C(CL_INVALID_COMMAND_QUEUE)
    C(CL_INVALID_MEM_OBJECT) C(CL_INVALID_PROGRAM) C(CL_INVALID_PROGRAM_EXECUTABLE) C(CL_INVALID_KERNEL_NAME) C(CL_INVALID_KERNEL)
    C(CL_INVALID_ARG_INDEX) C(CL_INVALID_ARG_VALUE) C(CL_INVALID_ARG_SIZE) C(CL_INVALID_KERNEL_ARGS) C(CL_INVALID_WORK_DIMENSION)
    C(CL_INVALID_WORK_GROUP_SIZE) C(CL_INVALID_WORK_ITEM_SIZE) C(CL_INVALID_GLOBAL_OFFSET) C(CL_INVALID_EVENT)
    C(CL_INVALID_BUFFER_SIZE) C(CL_INVALID_GLOBAL_WORK_SIZE)
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
#undef C
    default: return "CL_UNKNOWN_ERROR";
  }
}

void check(cl_int err, const char* what) {
  if (err != CL_SUCCESS) throw std::runtime_error(fmt::format("OpenCL {}: {} ({})", what, error_name(err), err));
}

json DeviceInfo::to_json() const {
  return {{"platform", platform}, {"device", device}, {"platform_name", platform_name}, {"device_name", device_name},
          {"vendor", vendor}, {"version", version}, {"platform_version", platform_version},
          {"driver_version", driver_version}, {"type", type}, {"global_mem_bytes", global_mem_bytes},
          {"max_work_group", max_work_group}, {"compute_units", compute_units}};
}

static std::string platform_str(cl_platform_id p, cl_platform_info what) {
  std::size_t n = 0;
  clGetPlatformInfo(p, what, 0, nullptr, &n);
  std::string s(n, '\0');
  clGetPlatformInfo(p, what, n, s.data(), nullptr);
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}
static std::string device_str(cl_device_id d, cl_device_info what) {
  std::size_t n = 0;
  clGetDeviceInfo(d, what, 0, nullptr, &n);
  std::string s(n, '\0');
  clGetDeviceInfo(d, what, n, s.data(), nullptr);
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

static std::vector<cl_platform_id> platforms() {
  cl_uint n = 0;
  if (clGetPlatformIDs(0, nullptr, &n) != CL_SUCCESS || n == 0) return {};
  std::vector<cl_platform_id> ps(n);
  clGetPlatformIDs(n, ps.data(), nullptr);
  return ps;
}
static std::vector<cl_device_id> devices(cl_platform_id p) {
  cl_uint n = 0;
  if (clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &n) != CL_SUCCESS || n == 0) return {};
  std::vector<cl_device_id> ds(n);
  clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, n, ds.data(), nullptr);
  return ds;
}

static DeviceInfo describe_device(int pi, cl_platform_id p, int di, cl_device_id d) {
  DeviceInfo info;
  info.platform = pi;
  info.device = di;
  info.platform_name = platform_str(p, CL_PLATFORM_NAME);
  info.device_name = device_str(d, CL_DEVICE_NAME);
  info.vendor = device_str(d, CL_DEVICE_VENDOR);
  info.version = device_str(d, CL_DEVICE_VERSION);
  info.platform_version = platform_str(p, CL_PLATFORM_VERSION);
  info.driver_version = device_str(d, CL_DRIVER_VERSION);
  cl_device_type t = 0;
  clGetDeviceInfo(d, CL_DEVICE_TYPE, sizeof t, &t, nullptr);
  info.type = (t & CL_DEVICE_TYPE_GPU) ? "GPU" : (t & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator" : (t & CL_DEVICE_TYPE_CPU) ? "CPU" : "other";
  cl_ulong mem = 0;
  clGetDeviceInfo(d, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof mem, &mem, nullptr);
  info.global_mem_bytes = mem;
  clGetDeviceInfo(d, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof info.max_work_group, &info.max_work_group, nullptr);
  clGetDeviceInfo(d, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof info.compute_units, &info.compute_units, nullptr);
  return info;
}

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  auto ps = platforms();
  for (std::size_t i = 0; i < ps.size(); ++i) {
    auto ds = devices(ps[i]);
    for (std::size_t k = 0; k < ds.size(); ++k) out.push_back(describe_device(int(i), ps[i], int(k), ds[k]));
  }
  return out;
}

// Picks by index or by case-sensitive name substring.
template <class T, class NameFn>
static std::size_t select(const std::vector<T>& items, const json& sel, NameFn name, const std::string& where, const char* what) {
  if (sel.is_null()) return 0;
  if (sel.is_number_integer()) {
    long long i = sel.get<long long>();
    if (i < 0 || std::size_t(i) >= items.size())
      throw InputError(where, fmt::format("{} index {}", what, i), fmt::format("an index below {}", items.size()));
    return std::size_t(i);
  }
  if (sel.is_string()) {
    std::string names;
    for (std::size_t i = 0; i < items.size(); ++i) {
      std::string n = name(items[i]);
      if (n.find(sel.get<std::string>()) != std::string::npos) return i;
      names += (names.empty() ? "" : ", ") + n;
    }
    throw InputError(where, fmt::format("no {} named like \"{}\"", what, sel.get<std::string>()), "one of: " + names);
  }
  throw InputError(where, describe(sel), fmt::format("a {} index or name", what));
}

Device::Device(const json& selection, const std::string& unit_id) {
  std::string where = "unit " + unit_id + ": device";
  auto ps = platforms();
  if (ps.empty())
    throw InputError(where, "no OpenCL platform (the ICD loader found no driver in /etc/OpenCL/vendors)",
                     "an OpenCL runtime: a GPU driver or pocl-opencl-icd");
  json psel = selection.is_object() && selection.contains("platform") ? selection["platform"] : json();
  json dsel = selection.is_object() && selection.contains("device") ? selection["device"] : json();
  std::size_t pi = select(ps, psel, [](cl_platform_id p) { return platform_str(p, CL_PLATFORM_NAME); }, where, "platform");
  auto ds = devices(ps[pi]);
  if (ds.empty()) throw InputError(where, "platform " + platform_str(ps[pi], CL_PLATFORM_NAME) + " with no device", "a platform with a device");
  std::size_t di = select(ds, dsel, [](cl_device_id d) { return device_str(d, CL_DEVICE_NAME); }, where, "device");
  dev_ = ds[di];
  info_ = describe_device(int(pi), ps[pi], int(di), dev_);
  cl_int err;
  ctx_ = clCreateContext(nullptr, 1, &dev_, nullptr, nullptr, &err);
  check(err, "clCreateContext");
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
  queue_ = clCreateCommandQueue(ctx_, dev_, CL_QUEUE_PROFILING_ENABLE, &err);
#pragma GCC diagnostic pop
  check(err, "clCreateCommandQueue");
}

Device::~Device() {
  if (queue_) clReleaseCommandQueue(queue_);
  if (ctx_) clReleaseContext(ctx_);
}

cl_mem mem(const Buffer& b) { return b.device ? static_cast<cl_mem>(b.device.get()) : nullptr; }

void DeviceMemory::allocate(Buffer& b, std::size_t bytes) {
  b.space = name_;
  b.bytes = bytes;
  b.host.clear();
  std::size_t need = std::max<std::size_t>(bytes, 4);
  if (b.device && b.device_capacity >= need) return;
  cl_int err;
  cl_mem m = clCreateBuffer(dev_->context(), CL_MEM_READ_WRITE, need, nullptr, &err);
  check(err, "clCreateBuffer");
  b.device = std::shared_ptr<void>(static_cast<void*>(m), [](void* p) { clReleaseMemObject(static_cast<cl_mem>(p)); });
  b.device_capacity = need;
}

void DeviceMemory::copy_to_host(const Buffer& src, Buffer& dst) {
  dst.space = "host";
  dst.bytes = src.bytes;
  if (dst.host.size() < src.bytes) dst.host.resize(src.bytes);
  if (src.bytes)
    check(clEnqueueReadBuffer(dev_->queue(), mem(src), CL_TRUE, 0, src.bytes, dst.host.data(), 0, nullptr, nullptr), "clEnqueueReadBuffer");
}

void DeviceMemory::copy_from_host(const Buffer& src, Buffer& dst) {
  allocate(dst, src.bytes);
  if (src.bytes)
    check(clEnqueueWriteBuffer(dev_->queue(), mem(dst), CL_TRUE, 0, src.bytes, src.host.data(), 0, nullptr, nullptr), "clEnqueueWriteBuffer");
}

OpenClUnit::OpenClUnit(UnitSpec spec, std::shared_ptr<MemorySpace> memory) : Unit(std::move(spec), memory) {
  auto dm = std::dynamic_pointer_cast<DeviceMemory>(memory);
  if (!dm) throw InputError("unit " + id(), "an opencl unit whose memory space \"" + this->spec().memory + "\" is host memory",
                            "a memory space of its own (unified memory is modelled in the platform's links, not here)");
  dev_ = dm->device();
}

OpenClUnit::~OpenClUnit() {
  for (cl_event e : pending_) clReleaseEvent(e);
  for (auto& [k, v] : kernels_) clReleaseKernel(v);
  for (auto& [k, p] : programs_) clReleaseProgram(p);
}

cl_program OpenClUnit::program(const std::string& name, const std::string& source, const std::string& options) {
  auto it = programs_.find(name);
  if (it != programs_.end()) return it->second;
  auto t0 = std::chrono::steady_clock::now();
  const char* src = source.c_str();
  std::size_t len = source.size();
  cl_int err;
  cl_program p = clCreateProgramWithSource(context(), 1, &src, &len, &err);
  check(err, "clCreateProgramWithSource");
  cl_device_id d = dev_->id();
  err = clBuildProgram(p, 1, &d, options.c_str(), nullptr, nullptr);
  if (err != CL_SUCCESS) {
    std::size_t n = 0;
    clGetProgramBuildInfo(p, d, CL_PROGRAM_BUILD_LOG, 0, nullptr, &n);
    std::string log(n, '\0');
    clGetProgramBuildInfo(p, d, CL_PROGRAM_BUILD_LOG, n, log.data(), nullptr);
    clReleaseProgram(p);
    throw std::runtime_error("OpenCL program " + name + " failed to build: " + log);
  }
  double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  builds_.push_back({{"program", name}, {"build_ms", ms}});
  programs_[name] = p;
  return p;
}

cl_kernel OpenClUnit::kernel(const std::string& program_name, const std::string& kernel_name) {
  auto key = std::make_pair(program_name, kernel_name);
  auto it = kernels_.find(key);
  if (it != kernels_.end()) return it->second;
  auto pit = programs_.find(program_name);
  if (pit == programs_.end()) throw std::logic_error("OpenCL program " + program_name + " not built");
  cl_int err;
  cl_kernel k = clCreateKernel(pit->second, kernel_name.c_str(), &err);
  check(err, ("clCreateKernel " + kernel_name).c_str());
  kernels_[key] = k;
  return k;
}

void OpenClUnit::enqueue(cl_kernel k, std::size_t global, std::size_t local) {
  cl_event e;
  check(clEnqueueNDRangeKernel(queue(), k, 1, nullptr, &global, local ? &local : nullptr, 0, nullptr, &e), "clEnqueueNDRangeKernel");
  pending_.push_back(e);
}

void OpenClUnit::enqueue2d(cl_kernel k, std::size_t gx, std::size_t gy, std::size_t lx, std::size_t ly) {
  cl_event e;
  std::size_t g[2] = {gx, gy}, l[2] = {lx, ly};
  check(clEnqueueNDRangeKernel(queue(), k, 2, nullptr, g, (lx && ly) ? l : nullptr, 0, nullptr, &e), "clEnqueueNDRangeKernel");
  pending_.push_back(e);
}

std::int64_t OpenClUnit::finish_and_collect_ns() {
  check(clFinish(queue()), "clFinish");
  std::int64_t total = 0;
  for (cl_event e : pending_) {
    cl_ulong s = 0, t = 0;
    if (clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_START, sizeof s, &s, nullptr) == CL_SUCCESS &&
        clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_END, sizeof t, &t, nullptr) == CL_SUCCESS && t >= s)
      total += std::int64_t(t - s);
    clReleaseEvent(e);
  }
  pending_.clear();
  return total;
}

void OpenClUnit::synchronize() { check(clFinish(queue()), "clFinish"); }

json OpenClUnit::describe() const { return {{"device", dev_->info().to_json()}, {"builds", builds_}}; }

void register_unit_kind(UnitRegistry& r) {
  r.add(
      "opencl", [](const UnitSpec& s, std::shared_ptr<MemorySpace> m) { return std::make_unique<OpenClUnit>(s, std::move(m)); },
      [](const UnitSpec& s) { return std::make_shared<DeviceMemory>(s.memory, std::make_shared<Device>(s.device, s.id)); });
}

}  // namespace adequa::ocl
