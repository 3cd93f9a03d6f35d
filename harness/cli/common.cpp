#include "harness/cli/common.hpp"

#include <charconv>
#include <filesystem>

#include "algorithms/synth/synth.hpp"
#include "harness/units/unit.hpp"
#include "harness/util/error.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

namespace adequa::cli {

void AlgorithmArgs::add_to(CLI::App* app) {
  app->add_option("--algorithm", algorithm, "Registered algorithm (see `adequa graph show --help`)");
  app->add_option("--graph", graph, "A graph file (adequa.graph/1) run as a synthetic workload");
  app->add_option("--preset", preset, "Algorithm preset: a name or a JSON file");
  app->add_option("--dataset", dataset, "Dataset folder");
  app->add_option("--compat", compat, "Behaviour variant (ratslam: openratslam)");
  app->add_option("--extractor", extractor, "Feature extractor (hoofr: hoofr or orb)");
}

std::unique_ptr<Algorithm> AlgorithmArgs::create(bool graph_only) const {
  if (algorithm.empty() == graph.empty()) throw InputError("command line", algorithm.empty() ? "neither --algorithm nor --graph" : "both --algorithm and --graph",
                                                           "exactly one of --algorithm NAME or --graph FILE");
  if (!dataset.empty() && !std::filesystem::exists(dataset))
    throw InputError("--dataset " + dataset, "no such file or folder", "an existing dataset folder");
  if (!graph.empty()) {
    if (!preset.empty() || !dataset.empty()) throw InputError("--graph", "--preset or --dataset with a graph file", "no preset or dataset: graph files are synthetic workloads");
    return std::make_unique<synth::SynthAlgorithm>(Graph::load(graph), graph);
  }
  AlgorithmOptions o;
  o.preset = preset;
  o.dataset = dataset;
  o.compat = compat;
  o.graph_only = graph_only;
  if (!extractor.empty()) o.extra["extractor"] = extractor;
  return AlgorithmRegistry::instance().get(algorithm).create(o);
}

std::string AlgorithmArgs::name() const { return algorithm.empty() ? graph : algorithm; }

json AlgorithmArgs::provenance() const {
  json j;
  if (!algorithm.empty()) j["algorithm"] = algorithm;
  if (!graph.empty()) j["graph"] = graph;
  if (!preset.empty()) j["preset"] = preset;
  if (!dataset.empty()) j["dataset"] = dataset;
  if (!compat.empty()) j["compat"] = compat;
  if (!extractor.empty()) j["extractor"] = extractor;
  return j;
}

std::uint64_t parse_seed(const std::string& flag, const std::string& text) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end)
    throw InputError(flag, "\"" + text + "\"", "a seed in [0, 18446744073709551615]");
  return v;
}

Platform load_platform(const std::string& path) {
  if (!path.empty()) return Platform::load(path);
  bool opencl = false;
#ifdef ADEQUA_HAVE_OPENCL
  opencl = !ocl::list_devices().empty();
#endif
  return Platform::local_default(opencl);
}

}  // namespace adequa::cli
