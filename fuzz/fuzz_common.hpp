#pragma once
// What a loader may do with arbitrary bytes: return, or throw InputError (bad input, exit 2).
// Anything else — another exception, a crash, a sanitizer report — is a bug libFuzzer reports.
#include <cstddef>
#include <cstdint>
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
