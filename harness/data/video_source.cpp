#include "harness/data/video_source.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <mutex>

#include "harness/util/error.hpp"

namespace adequa {
namespace fs = std::filesystem;

namespace {
using OpenFn = VideoSource* (*)(const char*);

OpenFn load_module() {
  static std::once_flag once;
  static OpenFn fn = nullptr;
  static std::string tried;
  std::call_once(once, [] {
    std::vector<fs::path> candidates;
    if (const char* e = std::getenv("ADEQUA_VIDEOIO_MODULE"); e && *e) candidates.emplace_back(e);
    char exe[4096] = {0};
    ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) candidates.push_back(fs::path(std::string(exe, std::size_t(n))).parent_path() / "libadequa_videoio.so");
    candidates.emplace_back(ADEQUA_VIDEOIO_MODULE);
    for (const auto& c : candidates) {
      tried += (tried.empty() ? "" : ", ") + c.string();
      if (void* h = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL)) {
        fn = reinterpret_cast<OpenFn>(::dlsym(h, "adequa_videoio_open"));
        if (fn) return;
      }
    }
  });
  if (!fn) throw InputError("video reader", "no videoio module (looked for " + tried + ")", "libadequa_videoio.so, built with adequa");
  return fn;
}
}  // namespace

std::unique_ptr<VideoSource> open_video_source(const fs::path& file) {
  return std::unique_ptr<VideoSource>(load_module()(file.c_str()));
}

}  // namespace adequa
