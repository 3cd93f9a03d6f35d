#pragma once
// What a loader may do with arbitrary bytes: return, or throw InputError (bad input, exit 2).
// Anything else — another exception, a crash, a sanitizer report — is a bug libFuzzer reports.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "harness/util/error.hpp"

#define ADEQUA_FUZZ_TARGET(body)                                                  \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) { \
    std::string text(reinterpret_cast<const char*>(data), n);                     \
    try {                                                                         \
      body                                                                        \
    } catch (const adequa::InputError&) {                                         \
    }                                                                             \
    return 0;                                                                     \
  }

namespace adequa::fuzz {

// The readers that take a path (KITTI, CSV) get the input through a file of the given name in a
// per-process folder (in /dev/shm when it exists, so the fuzzer does not wear out a disk); the
// name matters because the messages and some readers look at it.
inline std::filesystem::path input_file(const std::string& name, const std::string& text) {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    std::filesystem::path d = base / ("adequa-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  std::filesystem::path p = dir / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc).write(text.data(), static_cast<std::streamsize>(text.size()));
  return p;
}

}  // namespace adequa::fuzz
