// The "hoofr" OpenCL program: its text, its kernels, launches with profiling events.
#ifdef ADEQUA_HAVE_OPENCL
#include <chrono>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"

namespace adequa::hoofr::ocl {

const std::string& kernel_source() {
  static const std::string s = std::string(
#include "algorithms/hoofr/opencl/prelude.inc"
                               ) +
                               std::string(
#include "algorithms/hoofr/opencl/kernels.inc"
                                   ) +
                               std::string(
#include "algorithms/hoofr/opencl/pose_graph.inc"
                               );
  return s;
}

DevBuf::~DevBuf() {
  if (mem_) clReleaseMemObject(mem_);
}

void DevBuf::ensure(cl_context ctx, std::size_t bytes) {
  bytes = std::max<std::size_t>(bytes, 16);
  if (mem_ && cap_ >= bytes) return;
  if (mem_) clReleaseMemObject(mem_);
  mem_ = nullptr;
  cl_int err;
  // Grow by half again, so that slowly growing inputs do not reallocate every frame.
  const std::size_t cap = std::max(bytes, cap_ + cap_ / 2);
  mem_ = clCreateBuffer(ctx, CL_MEM_READ_WRITE, cap, nullptr, &err);
  adequa::ocl::check(err, "clCreateBuffer");
  cap_ = cap;
}

Kernels::Kernels(adequa::ocl::OpenClUnit& unit) : unit_(unit) {
  std::size_t n = 0;
  clGetDeviceInfo(unit.device().id(), CL_DEVICE_EXTENSIONS, 0, nullptr, &n);
  std::string ext(n, '\0');
  clGetDeviceInfo(unit.device().id(), CL_DEVICE_EXTENSIONS, n, ext.data(), nullptr);
  fp64_ = ext.find("cl_khr_fp64") != std::string::npos;
  // Built once per unit: OpenClUnit::program caches by name and records the build time.
  unit_.program("hoofr", kernel_source(), "-cl-std=CL1.2");
}

Kernels::~Kernels() {
  for (auto& [n, e] : pending_) clReleaseEvent(e);
}

cl_kernel Kernels::get(const char* name) { return unit_.kernel("hoofr", name); }

void Kernels::launch(const char* name, cl_kernel k, std::size_t gx, std::size_t gy) {
  if (gx == 0) return;
  cl_event e;
  const auto t0 = std::chrono::steady_clock::now();
  // Fixed work-group sizes (the global size rounded up; every kernel ignores items past its
  // range): the runtime then compiles one work-group function per kernel instead of one per
  // level size (POCL does so lazily, at a cost of tens of milliseconds each).
  auto up = [](std::size_t n, std::size_t m) { return (n + m - 1) / m * m; };
  if (gy == 0) {
    const std::size_t g = up(gx, 64), l = 64;
    adequa::ocl::check(clEnqueueNDRangeKernel(queue(), k, 1, nullptr, &g, &l, 0, nullptr, &e), name);
  } else {
    const std::size_t g[2] = {up(gx, 16), up(gy, 4)}, l[2] = {16, 4};
    adequa::ocl::check(clEnqueueNDRangeKernel(queue(), k, 2, nullptr, g, l, 0, nullptr, &e), name);
  }
  if (sync_each) {
    adequa::ocl::check(clWaitForEvents(1, &e), "clWaitForEvents");
    wall_.wall_ns[name] += std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
  }
  pending_.emplace_back(name, e);
}

Kernels::Times Kernels::collect() {
  adequa::ocl::check(clFinish(queue()), "clFinish");
  Times t = std::move(wall_);
  wall_ = Times{};
  for (auto& [name, e] : pending_) {
    cl_ulong s = 0, f = 0;
    if (clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_START, sizeof s, &s, nullptr) == CL_SUCCESS &&
        clGetEventProfilingInfo(e, CL_PROFILING_COMMAND_END, sizeof f, &f, nullptr) == CL_SUCCESS && f >= s) {
      t.device_ns[name] += std::int64_t(f - s);
      t.total_device_ns += std::int64_t(f - s);
    }
    ++t.launches[name];
    clReleaseEvent(e);
  }
  pending_.clear();
  return t;
}

void Kernels::write(cl_mem m, std::size_t offset, std::size_t bytes, const void* src) {
  if (bytes) adequa::ocl::check(clEnqueueWriteBuffer(queue(), m, CL_TRUE, offset, bytes, src, 0, nullptr, nullptr), "clEnqueueWriteBuffer");
}

void Kernels::read(cl_mem m, std::size_t offset, std::size_t bytes, void* dst) {
  if (bytes) adequa::ocl::check(clEnqueueReadBuffer(queue(), m, CL_TRUE, offset, bytes, dst, 0, nullptr, nullptr), "clEnqueueReadBuffer");
}

void Kernels::fill_zero(cl_mem m, std::size_t offset, std::size_t bytes) {
  if (!bytes) return;
  const cl_uchar zero = 0;
  adequa::ocl::check(clEnqueueFillBuffer(queue(), m, &zero, 1, offset, bytes, 0, nullptr, nullptr), "clEnqueueFillBuffer");
}

}  // namespace adequa::hoofr::ocl
#endif
