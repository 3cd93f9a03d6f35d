// Registers the synthetic workload as algorithm "synth" (a random layered DAG, 8 blocks, seed 1;
// `adequa run --graph FILE` runs any other).
#include "algorithms/synth/synth.hpp"
#include "harness/exec/algorithm.hpp"
#include "harness/util/error.hpp"

namespace {
const bool registered = [] {
  adequa::AlgorithmRegistry::instance().add(
      {"synth", "synthetic workload: random layered DAG of calibrated compute/memory blocks (8 blocks, seed 1)",
       [](const adequa::AlgorithmOptions& o) -> std::unique_ptr<adequa::Algorithm> {
         if (!o.dataset.empty() || !o.preset.empty())
           throw adequa::InputError("--algorithm synth", "--preset or --dataset", "neither (use `adequa graph synth` to make other graphs)");
         return std::make_unique<adequa::synth::SynthAlgorithm>(adequa::synth::make_synthetic_graph({}));
       }});
  return true;
}();
}  // namespace
