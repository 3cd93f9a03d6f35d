#include "harness/util/machine.hpp"

#include <sys/utsname.h>
#include <unistd.h>

#include <fstream>
#include <string>
#include <thread>

#include "harness/util/hash.hpp"

namespace adequa {

namespace {
std::string first_line(const char* path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
  return line;
}

std::string compiler() {
#if defined(__clang__)
  return std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("g++ ") + __VERSION__;
#else
  return "unknown";
#endif
}
}  // namespace

json load_average() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  if (!(in >> a >> b >> c)) return json::array();
  return json::array({a, b, c});
}

json machine_context() {
  json m;
  struct utsname u {};
  if (::uname(&u) == 0) {
    m["system"] = std::string(u.sysname) + " " + u.release;
    m["arch"] = u.machine;
    m["host"] = u.nodename;
  }
  std::ifstream cpu("/proc/cpuinfo");
  bool model = false, mhz = false;
  for (std::string line; (!model || !mhz) && std::getline(cpu, line);) {
    auto k = line.find(':');
    if (k == std::string::npos || k + 2 > line.size()) continue;
    if (!model && line.rfind("model name", 0) == 0) {
      m["cpu"] = line.substr(k + 2);
      model = true;
    } else if (!mhz && line.rfind("cpu MHz", 0) == 0) {
      try {
        m["cpu_mhz"] = std::stod(line.substr(k + 2));
      } catch (const std::exception&) {
      }
      mhz = true;
    }
  }
  m["cores"] = std::thread::hardware_concurrency();
  std::string gov = first_line("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor");
  m["governor"] = gov.empty() ? "unavailable" : gov;
  m["load_average"] = load_average();
  m["compiler"] = compiler();
#ifdef NDEBUG
  m["build_type"] = "optimised (NDEBUG)";
#else
  m["build_type"] = "debug (assertions on)";
#endif
  m["commit"] = source_commit();
  return m;
}

}  // namespace adequa
