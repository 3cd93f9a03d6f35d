#include "fuzz/fuzz_common.hpp"
#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::Mapping m = adequa::Mapping::from_json(adequa::parse_json(text, "fuzz.json"), "fuzz.json");
  adequa::Graph g;
  g.add_block({.id = "A", .kinds = {"cpu"}});
  g.add_block({.id = "B", .kinds = {"cpu", "cpu_pool"}, .splittable = true});
  m.validate(g, adequa::Platform::local_default(false), "fuzz.json");
  (void)adequa::Mapping::from_json(m.to_json(), "round-trip");
})
