#include "fuzz/fuzz_common.hpp"
#include "harness/graph/graph.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::Graph g = adequa::Graph::from_json(adequa::parse_json(text, "fuzz.json"), "fuzz.json");
  (void)g.topological_order();
  (void)adequa::to_dot(g);
  (void)adequa::Graph::from_json(g.to_json(), "round-trip");
})
