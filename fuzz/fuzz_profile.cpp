#include "fuzz/fuzz_common.hpp"
#include "harness/model/profile.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::Profile p = adequa::Profile::from_json(adequa::parse_json(text, "fuzz.json"), "fuzz.json");
  (void)adequa::Profile::from_json(p.to_json(), "round-trip");
})
