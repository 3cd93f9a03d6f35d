#include "harness/units/calibrate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <thread>

#include <fmt/format.h>

#include "harness/util/stats.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

namespace adequa {

namespace {
struct Fit {
  double latency_us = 0, bandwidth_gbps = 0, r2 = 0;
};

// Least squares t_ms = a + b·bytes on relative residuals (rows weighted by 1/t), so the small
// copies that fix the latency count as much as the large ones that fix the bandwidth;
// latency = a, bandwidth = 1 / b.
Fit fit_link(const std::vector<double>& bytes, const std::vector<double>& ms) {
  Eigen::MatrixXd A(bytes.size(), 2);
  Eigen::VectorXd y(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    double w = 1.0 / std::max(ms[i], 1e-9);
    A(Eigen::Index(i), 0) = w;
    A(Eigen::Index(i), 1) = bytes[i] * w;
    y(Eigen::Index(i)) = ms[i] * w;
  }
  Eigen::Vector2d x = A.colPivHouseholderQr().solve(y);
  Fit f;
  double smallest = *std::min_element(ms.begin(), ms.end());
  f.latency_us = std::clamp(x(0), 0.0, smallest) * 1e3;  // a negative intercept is noise
  double slope = std::max(x(1), 1e-15);                    // ms per byte
  f.bandwidth_gbps = 1.0 / slope * 1e3 / 1e9;
  // Goodness of fit on the times themselves (not the weighted rows).
  double mean = 0, ss_tot = 0, ss_res = 0;
  for (double t : ms) mean += t / double(ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) {
    double pred = f.latency_us * 1e-3 + bytes[i] * slope;
    ss_tot += (ms[i] - mean) * (ms[i] - mean);
    ss_res += (ms[i] - pred) * (ms[i] - pred);
  }
  f.r2 = ss_tot > 0 ? 1.0 - ss_res / ss_tot : 1.0;
  return f;
}
}  // namespace

Platform calibrate_local(const CalibrationOptions& o) {
  Platform p;
  p.name = "local";
  int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  p.units.push_back({"cpu0", "cpu", "host", 1, 0, 0, json::object()});
  p.units.push_back({"pool0", "cpu_pool", "host", hw, 0, 0, json::object()});
  json cal = {{"hardware_threads", hw}, {"repeats", o.repeats}};
#ifdef ADEQUA_HAVE_OPENCL
  if (ocl::list_devices().empty()) {
    cal["note"] = "no OpenCL device found: CPU-only platform";
  } else {
    UnitSpec spec{"ocl0", "opencl", "ocl0", 1, 0, 0, o.device};
    auto dev = std::make_shared<ocl::Device>(o.device, "ocl0");
    auto memspace = std::make_shared<ocl::DeviceMemory>("ocl0", dev);
    ocl::OpenClUnit unit(spec, memspace);
    cal["device"] = dev->info().to_json();
    std::vector<double> sizes;
    for (std::size_t b = 64; b <= o.max_bytes; b *= 4) sizes.push_back(double(b));
    std::vector<double> h2d, d2h;
    json samples = json::array();
    for (double sz : sizes) {
      if (o.on_step) o.on_step(fmt::format("copies of {} bytes", std::size_t(sz)));
      Buffer host, devbuf, back;
      host.host.assign(std::size_t(sz), std::byte{1});
      host.bytes = std::size_t(sz);
      memspace->copy_from_host(host, devbuf);  // warm-up (allocation)
      memspace->copy_to_host(devbuf, back);
      std::vector<double> up, down;
      for (int r = 0; r < o.repeats; ++r) {
        auto t0 = std::chrono::steady_clock::now();
        memspace->copy_from_host(host, devbuf);
        auto t1 = std::chrono::steady_clock::now();
        memspace->copy_to_host(devbuf, back);
        auto t2 = std::chrono::steady_clock::now();
        up.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        down.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
      }
      double mu = compute_stats(up).median, md = compute_stats(down).median;
      h2d.push_back(mu);
      d2h.push_back(md);
      samples.push_back({{"bytes", std::size_t(sz)}, {"host_to_device_ms", mu}, {"device_to_host_ms", md}});
    }
    Fit fu = fit_link(sizes, h2d), fd = fit_link(sizes, d2h);
    if (o.on_step) o.on_step("kernel launch overhead");
    unit.program("calibrate", "__kernel void empty(__global int* x) { if (get_global_id(0) == 1u << 30) x[0] = 1; }");
    cl_kernel k = unit.kernel("calibrate", "empty");
    Buffer scratch;
    memspace->allocate(scratch, 4);
    cl_mem m = ocl::mem(scratch);
    ocl::set_args(k, m);
    std::vector<double> launch, device;
    for (int r = 0; r < std::max(20, o.repeats * 3); ++r) {
      auto t0 = std::chrono::steady_clock::now();
      unit.enqueue(k, 1);
      std::int64_t ns = unit.finish_and_collect_ns();
      launch.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      device.push_back(double(ns) * 1e-3);
    }
    p.units.push_back(spec);
    p.links.push_back({"host", "ocl0", fu.latency_us, fu.bandwidth_gbps});
    p.links.push_back({"ocl0", "host", fd.latency_us, fd.bandwidth_gbps});
    cal["samples"] = samples;
    cal["fit"] = {{"host_to_device", {{"latency_us", fu.latency_us}, {"bandwidth_gbps", fu.bandwidth_gbps}, {"r2", fu.r2}}},
                  {"device_to_host", {{"latency_us", fd.latency_us}, {"bandwidth_gbps", fd.bandwidth_gbps}, {"r2", fd.r2}}}};
    cal["kernel_launch_us"] = {{"wall_median", compute_stats(launch).median}, {"device_median", compute_stats(device).median}};
    cal["builds"] = unit.describe()["builds"];
  }
#else
  cal["note"] = "built without OpenCL: CPU-only platform";
#endif
  p.extra["calibration"] = cal;
  p.validate("calibration");
  return p;
}

}  // namespace adequa
