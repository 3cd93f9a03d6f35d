// `adequa partition`: Graph + Profile + Platform (or an STG file) -> Mapping with its predicted
// schedule. Parses flags and calls partitioner/{cost,schedule,solve}.
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

#include "harness/cli/command.hpp"
#include "harness/model/paper_mapping.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/outdir.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/plot.hpp"
#include "harness/util/signal.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::cli {

namespace {

struct PartitionArgs {
  std::string graph, profile, platform, stg;
  int cores = 0;
  std::string model, objective = "latency", solver = "auto";  // model: empty = sync, or async with --stg
  double deadline_ms = 0;
  std::vector<std::string> pins, forbids;
  bool json_out = false, verbose = false, no_split = false, no_estimate = false;
  std::string out, gantt, trace, evaluate;
  double time_limit_s = 60;
  unsigned seed = 1;
  long long iterations = 0;
};

std::pair<std::string, std::string> parse_assign(const std::string& flag, const std::string& s) {
  auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size())
    throw InputError(flag + " " + s, "\"" + s + "\"", "BLOCK=UNIT");
  return {s.substr(0, eq), s.substr(eq + 1)};
}

json file_input(const std::string& path) { return {{"path", path}, {"hash", file_hash(path)}}; }

// A search stopped by SIGINT/SIGTERM still hands back its best mapping so far; it is written
// whole (write_file_atomic) and marked "interrupted": true so that nobody takes it for the result
// of the full search, and the command then exits 130.
bool was_interrupted(const partition::Summary& s) {
  return s.termination == partition::Termination::Interrupted || interrupt_requested();
}

void write_outputs(const PartitionArgs& a, const partition::Problem& p, const partition::Summary& s, const partition::Options& o,
                   const json& inputs, bool interrupted = false) {
  if (!a.out.empty()) {
    json m = partition::mapping_json(p, s, o, inputs);
    if (interrupted) m["interrupted"] = true;
    if (s.termination == partition::Termination::Failed) m["solver_failed"] = true;
    write_file_atomic(a.out, dump_pretty(m));
  }
  std::string title = fmt::format("{} {} {} ({})", p.name.empty() ? "graph" : p.name, s.solver, partition::to_string(o.model),
                                  partition::to_string(o.objective));
  if (!a.trace.empty()) write_file_atomic(a.trace, dump_pretty(partition::chrome_trace(p, s.schedule, title)));
  if (!a.gantt.empty()) run_plot("gantt", partition::gantt_data(p, s.schedule, title), a.gantt);
}

void run_partition(const PartitionArgs& a) {
  Graph g;
  Profile prof;
  Platform plat;
  json inputs;
  partition::BuildOptions bo;
  if (!a.stg.empty()) {
    if (!a.graph.empty() || !a.profile.empty() || !a.platform.empty())
      throw InputError("--stg", "--stg together with --graph/--profile/--platform", "either an STG file with --cores, or the three files");
    if (a.cores < 1) throw InputError("--cores", std::to_string(a.cores), "the number of identical cores (>= 1) for --stg");
    auto inst = partition::load_stg(a.stg, a.cores);
    g = std::move(inst.graph);
    prof = std::move(inst.profile);
    plat = std::move(inst.platform);
    inputs = {{"stg", file_input(a.stg)}, {"cores", a.cores}};
    bo.graph_where = bo.profile_where = a.stg;
    bo.platform_where = "--cores";
  } else {
    if (a.graph.empty() || a.profile.empty() || a.platform.empty())
      throw InputError("adequa partition", "missing input files", "--graph G --profile P --platform L (or --stg FILE --cores K)");
    g = Graph::load(a.graph);
    prof = Profile::load(a.profile);
    plat = Platform::load(a.platform);
    inputs = {{"graph", file_input(a.graph)}, {"profile", file_input(a.profile)}, {"platform", file_input(a.platform)}};
    bo.graph_where = a.graph;
    bo.profile_where = a.profile;
    bo.platform_where = a.platform;
  }
  for (const auto& s : a.pins) bo.pins.push_back(parse_assign("--pin", s));
  for (const auto& s : a.forbids) bo.forbids.push_back(parse_assign("--forbid", s));
  bo.split = !a.no_split;
  bo.estimate_from_events = !a.no_estimate;
  partition::Problem p = partition::build_problem(g, prof, plat, bo);

  partition::Options o;
  // The STG's optima are for identical processors with no communication, each running one task
  // at a time: the async model on --cores units in one memory space (load_stg). So --stg implies
  // --model async; an explicit --model sync is kept (one host thread: the sum of the costs on any
  // number of cores) but said to be another problem.
  std::string model = a.model.empty() ? (a.stg.empty() ? "sync" : "async") : a.model;
  o.model = partition::parse_model(model);
  if (!a.stg.empty() && o.model == partition::Model::Sync) {
    std::string note = "--stg with --model sync: one host thread runs every task, so the latency is the sum of the task costs for any "
                       "--cores; the STG's published optima are for --model async (the default with --stg)";
    std::fprintf(stderr, "adequa: note: %s\n", note.c_str());
    p.notes.push_back(note);
  }
  o.objective = partition::parse_objective(a.objective);
  if (a.deadline_ms != 0) o.deadline_ms = a.deadline_ms;
  o.time_limit_s = a.time_limit_s;
  o.seed = a.seed;
  o.anneal_iterations = a.iterations;
  if (a.time_limit_s <= 0) throw InputError("--time-limit-s", fmt::format("{}", a.time_limit_s), "a time limit > 0");

  if (!a.evaluate.empty()) {
    // Predict a given mapping (for example the paper's) under the same model.
    Mapping m = Mapping::load(a.evaluate);
    // A paper mapping (profiles/paper/*-paper.mapping.json) names the executable graph's blocks;
    // on the paper's own graph it is read through its paper_blocks.
    bool covers = true;
    for (const auto& b : g.blocks) covers = covers && m.assignment.count(b.id);
    if (!covers && m.extra.contains("paper_blocks")) m = to_paper_graph(m, g, a.evaluate);
    partition::Summary s;
    s.solver = "given";
    s.assignment = partition::assignment_from(p, m, a.evaluate);
    s.message = "prediction of " + a.evaluate;
    partition::finish_summary(p, o, s);
    inputs["mapping"] = file_input(a.evaluate);
    if (a.json_out) print_json(partition::mapping_json(p, s, o, inputs));
    else std::fputs(s.FullReport(p).c_str(), stdout);
    write_outputs(a, p, s, o, inputs);
    return;
  }

  if (a.solver == "all") {
    std::vector<std::pair<std::string, partition::Summary>> rows;
    std::vector<std::pair<std::string, std::string>> skipped;
    const partition::Summary* best = nullptr;
    bool interrupted = false;
    for (const auto& name : partition::solver_names()) {
      if (interrupt_requested()) {
        interrupted = true;
        break;
      }
      o.solver = name;
      if (auto why = partition::not_applicable(name, p, o); !why.empty()) {
        skipped.push_back({name, why});
        continue;
      }
      // A solver that fails (termination solver_failed) is one row; the next solver still runs.
      rows.push_back({name, partition::solve(p, o)});
      if (was_interrupted(rows.back().second)) {
        interrupted = true;
        break;
      }
    }
    for (const auto& [name, s] : rows)
      if (s.feasible && (!best || s.objective_value < best->objective_value - 1e-12 || (s.optimal && !best->optimal && s.objective_value <= best->objective_value + 1e-12)))
        best = &s;
    if (a.json_out) {
      json j = {{"format", "adequa.partition-comparison/1"}, {"inputs", inputs}, {"rows", json::array()}, {"skipped", json::object()}};
      for (const auto& [name, s] : rows) {
        partition::Options oo = o;
        oo.solver = name;
        json m = partition::mapping_json(p, s, oo, inputs);
        m["time_s"] = s.time_s;
        j["rows"].push_back(m);
      }
      for (const auto& [name, why] : skipped) j["skipped"][name] = why;
      if (interrupted) j["interrupted"] = true;
      print_json(j);
    } else {
      std::fputs(partition::comparison_table(p, rows, skipped).c_str(), stdout);
      if (best) std::fputs(("best: " + best->FullReport(p)).c_str(), stdout);
    }
    if (interrupted) {
      if (best) write_outputs(a, p, *best, o, inputs, true);
      throw Interrupted();
    }
    if (!best) throw InputError("--solver all", "no solver found a feasible mapping", "a feasible problem (check --deadline-ms)");
    write_outputs(a, p, *best, o, inputs);
    return;
  }

  o.solver = a.solver == "auto" ? partition::auto_solver(p, o) : a.solver;
  partition::Summary s = partition::solve(p, o);
  bool interrupted = was_interrupted(s);
  if (a.json_out) {
    json j = partition::mapping_json(p, s, o, inputs);
    j["time_s"] = s.time_s;
    if (interrupted) j["interrupted"] = true;
    print_json(j);
  } else {
    std::fputs(a.verbose ? s.FullReport(p).c_str() : (s.BriefReport() + "\n").c_str(), stdout);
  }
  if (interrupted) {
    // The best mapping so far, marked; none at all when the search had found none yet.
    if (s.feasible) write_outputs(a, p, s, o, inputs, true);
    throw Interrupted();
  }
  if (s.termination == partition::Termination::Failed) {
    // The solver failed (not the user, not the input): its seed's mapping is kept, marked, and the
    // command exits 1 with the solver's message.
    if (s.feasible) write_outputs(a, p, s, o, inputs);
    throw std::runtime_error(s.message);
  }
  if (!s.feasible)
    throw InputError("--deadline-ms", fmt::format("{:.6g} ms", a.deadline_ms),
                     "a deadline the " + o.solver + " mapping meets (" + s.message + "); try an exact solver or a longer deadline");
  write_outputs(a, p, s, o, inputs);
}

void register_partition(CLI::App& app) {
  static PartitionArgs storage;  // CLI11 keeps references to the option targets
  PartitionArgs* args = &storage;
  CLI::App* c = app.add_subcommand("partition", "Search the mapping of a graph on a platform from a profile (partitioning.md)");
  c->add_option("--graph", args->graph, "adequa.graph/1 file");
  c->add_option("--profile", args->profile, "adequa.profile/1 file");
  c->add_option("--platform", args->platform, "adequa.platform/1 file");
  c->add_option("--stg", args->stg, "Standard Task Graph Set file (instead of the three files)");
  c->add_option("--cores", args->cores, "identical cores for --stg (async model, no communication: the STG's problem)");
  c->add_option("--model", args->model,
                "sync (one host thread, the paper's model; the default) or async (one worker per unit; the default with --stg)");
  c->add_option("--objective", args->objective, "latency, period or energy")->capture_default_str();
  c->add_option("--solver", args->solver, "auto, exhaustive, mincut, milp, bnb, heft, peft, anneal, all")->capture_default_str();
  c->add_option("--deadline-ms", args->deadline_ms, "worst-case frame latency the mapping must meet");
  c->add_option("--pin", args->pins, "BLOCK=UNIT: run BLOCK on UNIT (repeatable)");
  c->add_option("--forbid", args->forbids, "BLOCK=UNIT: never run BLOCK on UNIT (repeatable)");
  c->add_option("--out", args->out, "write the mapping (adequa.mapping/1) here");
  c->add_option("--gantt", args->gantt, "draw the predicted schedule as a Gantt chart (PNG)");
  c->add_option("--trace", args->trace, "write the predicted schedule as a Chrome trace (Perfetto)");
  c->add_option("--evaluate", args->evaluate, "predict this mapping instead of searching");
  c->add_option("--time-limit-s", args->time_limit_s, "time limit of the exact solvers")->capture_default_str();
  c->add_option("--seed", args->seed, "anneal seed")->capture_default_str();
  c->add_option("--iterations", args->iterations, "anneal moves (0: from the problem size)");
  c->add_flag("--no-split", args->no_split, "do not split data-parallel blocks");
  c->add_flag("--no-estimate", args->no_estimate, "do not estimate times from callgrind events");
  c->add_flag("--json", args->json_out, "print the mapping as JSON");
  c->add_flag("--verbose", args->verbose, "print the full report (per-block table)");
  c->callback([args] {
    // Output files: absent or regular files (a symlink is resolved), never a device (issue 23).
    if (!args->out.empty()) args->out = check_output_file(args->out).string();
    if (!args->trace.empty()) args->trace = check_output_file(args->trace, "--trace").string();
    if (!args->gantt.empty()) args->gantt = check_output_file(args->gantt, "--gantt").string();
    run_partition(*args);
  });
}

}  // namespace

ADEQUA_COMMANDS(register_partition);

}  // namespace adequa::cli
