#include "fuzz/fuzz_common.hpp"
#include "harness/model/platform.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::Platform p = adequa::Platform::from_json(adequa::parse_json(text, "fuzz.json"), "fuzz.json");
  for (const auto& a : p.memory_spaces())
    for (const auto& b : p.memory_spaces()) (void)p.transfer_ms(a, b, 4096);
  (void)adequa::Platform::from_json(p.to_json(), "round-trip");
})
