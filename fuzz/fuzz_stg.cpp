// The Standard Task Graph Set reader (partitioner/cost/problem.hpp: parse_stg), then what
// `adequa partition --stg` does next: the graph's checks and the problem built from it. The first
// byte picks the core count (1..4) so that the platform side varies too.
#include "fuzz/fuzz_common.hpp"
#include "partitioner/cost/problem.hpp"

ADEQUA_FUZZ_TARGET({
  int cores = text.empty() ? 1 : 1 + static_cast<unsigned char>(text[0]) % 4;
  auto inst = adequa::partition::parse_stg(text, "fuzz.stg", cores);
  inst.graph.validate();
  adequa::partition::BuildOptions bo;
  bo.graph_where = bo.profile_where = "fuzz.stg";
  bo.platform_where = "--cores";
  (void)adequa::partition::build_problem(inst.graph, inst.profile, inst.platform, bo);
})
