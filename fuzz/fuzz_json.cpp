// Every JSON loader on one input (issue 23): the shared reader's depth limit and duplicate-key
// check, then the graph, platform, profile and mapping readers with their range checks. The
// dictionary fuzz/dict/json.dict gives the fuzzer the formats' keys, brackets for depth and the
// numbers at the bounds (2^53, 2^63, 2^64, 1e-320, 1e308).
#include "fuzz/fuzz_common.hpp"
#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"
#include "harness/model/profile.hpp"

namespace {
template <class F>
void each(F&& f) {
  try {
    f();
  } catch (const adequa::InputError&) {
  }
}
}  // namespace

ADEQUA_FUZZ_TARGET({
  const adequa::json j = adequa::parse_json(text, "fuzz.json");
  (void)j.dump(2);  // the depth limit bounds the library's recursion here
  adequa::Graph g;
  bool have_graph = false;
  each([&] {
    g = adequa::Graph::from_json(j, "fuzz.json");
    have_graph = true;
    (void)g.topological_order();
    (void)adequa::to_dot(g);
    (void)adequa::Graph::from_json(g.to_json(), "round-trip");
  });
  each([&] {
    adequa::Platform p = adequa::Platform::from_json(j, "fuzz.json");
    for (const auto& a : p.memory_spaces())
      for (const auto& b : p.memory_spaces()) (void)p.transfer_ms(a, b, 4096);
    (void)adequa::Platform::from_json(p.to_json(), "round-trip");
  });
  each([&] { (void)adequa::Profile::from_json(adequa::Profile::from_json(j, "fuzz.json").to_json(), "round-trip"); });
  each([&] {
    adequa::Mapping m = adequa::Mapping::from_json(j, "fuzz.json");
    if (have_graph) m.validate(g, adequa::Platform::local_default(false), "fuzz.json");
  });
})
