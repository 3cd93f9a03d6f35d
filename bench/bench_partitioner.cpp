// Partitioner speed targets (issue 7): mincut on 10 000 blocks < 100 ms; heft/peft on 10 000
// blocks < 200 ms; exhaustive on 20 blocks < 2 s; milp/bnb prove optimality on 12-block async
// problems (2 cores + 1 GPU) < 10 s; every solver on the paper's RatSLAM and HOOFR graphs < 1 s;
// issue 22: bnb and milp on 24-block async problems on 3 units within 60 s.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "partitioner/solve/solver.hpp"

using namespace adequa;
using namespace adequa::partition;

namespace {

// A random layered DAG: `width` blocks per layer, each fed by 1-3 blocks of the previous two
// layers; cpu and gpu times in 0.1-10 ms, buffers of up to 2 MB.
Problem layered(int n, int cores, unsigned seed, int width) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> t(0.1, 10), u01(0, 1);
  Graph g;
  g.name = "layered" + std::to_string(n);
  Profile prof;
  Platform plat;
  for (int c = 0; c < cores; ++c) plat.units.push_back({"cpu" + std::to_string(c), "cpu", "host", 1, 10, 1, json::object()});
  plat.units.push_back({"gpu0", "gpu", "dev", 1, 30, 3, json::object()});
  plat.links = {{"host", "dev", 10, 3}, {"dev", "host", 10, 3}};
  for (int i = 0; i < n; ++i) {
    BlockSpec b;
    b.id = "B" + std::to_string(i);
    b.kinds = {"cpu", "gpu"};
    g.add_block(b);
    prof.blocks[b.id].time_ms["cpu"].mean = t(rng);
    prof.blocks[b.id].time_ms["gpu"].mean = t(rng) * 0.5;
  }
  for (int i = width; i < n; ++i) {
    int layer = i / width;
    int lo = std::max(0, (layer - 2) * width), hi = layer * width - 1;
    int np = 1 + int(u01(rng) * 3);
    std::vector<int> seen;
    for (int k = 0; k < np; ++k) {
      int p = std::uniform_int_distribution<int>(lo, hi)(rng);
      if (std::find(seen.begin(), seen.end(), p) != seen.end()) continue;
      seen.push_back(p);
      g.connect("B" + std::to_string(p), "out", "B" + std::to_string(i), "in" + std::to_string(p), std::uint64_t(u01(rng) * 2e6));
    }
  }
  return build_problem(g, prof, plat);
}

Options opts(const std::string& solver, Model m) {
  Options o;
  o.solver = solver;
  o.model = m;
  o.time_limit_s = 60;
  return o;
}

void report(benchmark::State& st, const Summary& s) {
  st.counters["objective"] = s.objective_value;
  st.counters["optimal"] = s.optimal ? 1 : 0;
  st.counters["nodes"] = double(s.nodes);
}

void BM_Mincut10k(benchmark::State& st) {
  Problem p = layered(10000, 1, 1, 100);
  Summary s;
  for (auto _ : st) s = solve_mincut(p, opts("mincut", Model::Sync));
  report(st, s);
}
BENCHMARK(BM_Mincut10k)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_Mincut10kWithScheduleAndCheck(benchmark::State& st) {
  Problem p = layered(10000, 1, 1, 100);
  Summary s;
  for (auto _ : st) s = solve(p, opts("mincut", Model::Sync));
  report(st, s);
}
BENCHMARK(BM_Mincut10kWithScheduleAndCheck)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_List10k(benchmark::State& st, const char* solver) {
  Problem p = layered(10000, 2, 2, 100);
  Summary s;
  for (auto _ : st) s = solver[0] == 'h' ? solve_heft(p, opts(solver, Model::Async)) : solve_peft(p, opts(solver, Model::Async));
  Options o = opts(solver, Model::Async);
  finish_summary(p, o, s);
  report(st, s);
}
BENCHMARK_CAPTURE(BM_List10k, heft, "heft")->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(BM_List10k, peft, "peft")->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_Exhaustive20(benchmark::State& st) {
  Problem p = layered(20, 1, 3, 4);
  Summary s;
  for (auto _ : st) s = solve(p, opts("exhaustive", Model::Sync));
  report(st, s);
}
BENCHMARK(BM_Exhaustive20)->Unit(benchmark::kMillisecond)->Iterations(3);

// Energy objective: the per-block weights differ from the latency ones (2^20 assignments before
// pruning).
void BM_Exhaustive20Energy(benchmark::State& st) {
  Problem p = layered(20, 1, 3, 4);
  Options o = opts("exhaustive", Model::Sync);
  o.objective = Objective::Energy;
  Summary s;
  for (auto _ : st) s = solve(p, o);
  report(st, s);
}
BENCHMARK(BM_Exhaustive20Energy)->Unit(benchmark::kMillisecond)->Iterations(1);

// Exact async solves on random layered graphs: 12 blocks (issue 7: proofs < 10 s) and issue 22's
// scale target, 24 blocks, within the 60 s limit. Both on 3 units (2 cpu + 1 gpu); "optimal" says
// whether the proof came (1) or the limit (0).
void BM_ExactAsync(benchmark::State& st, const char* solver, int blocks, int width) {
  Problem p = layered(blocks, 2, unsigned(st.range(0)), width);
  Summary s;
  for (auto _ : st) s = solve(p, opts(solver, Model::Async));
  report(st, s);
}
void BM_Exact12Async(benchmark::State& st, const char* solver) { BM_ExactAsync(st, solver, 12, 3); }
void BM_Exact24Async(benchmark::State& st, const char* solver) { BM_ExactAsync(st, solver, 24, 4); }
BENCHMARK_CAPTURE(BM_Exact12Async, bnb, "bnb")->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Exact12Async, milp, "milp")->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Exact24Async, bnb, "bnb")->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Exact24Async, milp, "milp")->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_PaperGraphs(benchmark::State& st) {
  namespace fs = std::filesystem;
  fs::path root = ADEQUA_SOURCE_DIR;
  struct Case {
    const char *graph, *profile, *platform;
  } cases[] = {{"ratslam", "ratslam-laptop", "paper-laptop-i7-mx110"},
               {"ratslam", "ratslam-tx1", "paper-jetson-tx1"},
               {"hoofr", "hoofr-laptop", "paper-laptop-i7-mx110"},
               {"hoofr", "hoofr-tx1", "paper-jetson-tx1"}};
  std::vector<Problem> probs;
  for (const auto& c : cases)
    probs.push_back(build_problem(Graph::load((root / "profiles/paper" / (std::string(c.graph) + ".graph.json")).string()),
                                  Profile::load((root / "profiles/paper" / (std::string(c.profile) + ".profile.json")).string()),
                                  Platform::load((root / "scenarios" / (std::string(c.platform) + ".json")).string())));
  int runs = 0;
  for (auto _ : st)
    for (const auto& p : probs)
      for (Model m : {Model::Sync, Model::Async})
        for (const auto& name : solver_names()) {
          Options o = opts(name, m);
          if (!not_applicable(name, p, o).empty()) continue;
          benchmark::DoNotOptimize(solve(p, o));
          ++runs;
        }
  st.counters["solves_per_iteration"] = double(runs) / double(st.iterations());
}
BENCHMARK(BM_PaperGraphs)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
