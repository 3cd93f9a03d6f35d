// The callgrind parser (partitioner/callgrind/parser.hpp) on arbitrary text, with and without the
// totals check, then everything a caller does with the parts: inclusive costs, merging, names.
#include "fuzz/fuzz_common.hpp"
#include "partitioner/callgrind/parser.hpp"

ADEQUA_FUZZ_TARGET({
  using namespace adequa::callgrind;
  for (bool check : {true, false}) {
    CostTable all;
    ParseOptions opt;
    opt.check_totals = check;
    try {
      parse_text(text, "fuzz.out", [&](Part&& p) {
        (void)p.table.self_total();
        (void)p.table.inclusive();
        for (const auto& f : p.table.functions) (void)undecorate(f.name);
        all.merge(p.table);
      }, opt);
    } catch (const adequa::InputError&) {
    }
    (void)all.inclusive();
    (void)all.event_index("Ir");
  }
})
