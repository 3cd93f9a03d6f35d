// The partitioner against the Standard Task Graph Set's published optima (issue 22): every solver
// that applies to the STG's problem (async model, identical cores, no communication) on the STG
// files of a folder, compared with the optimum table there. Not shipped with the repository: the
// folder is given on the command line (../shared/data/stg holds 50/ and 100/ and optima.csv).
//
//   bench_stg DIR [--sizes 50,100] [--cores 2,4,8,16] [--first SIZE=N]... [--time-limit-s 10]
//             [--solvers heft,peft,anneal,bnb,milp] [--csv FILE]
//
// DIR/optima.csv: file,cores,lower,upper (lower == upper: the published optimum; else the range it
// lies in). Prints, per size, core count and solver (and "best", the least value of all of them):
// instances, hits (value = the published optimum, or <= the best known upper bound where the
// optimum is open), mean and largest gap to it, proofs (optimal: true), mean and largest time; then
// every disagreement: a claimed optimum that differs from the published one, a value below a
// published lower bound, a time limit overrun by more than 1 s.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "partitioner/solve/solver.hpp"

using namespace adequa;
using namespace adequa::partition;
namespace fs = std::filesystem;

namespace {

struct Row {
  std::string file;
  int size = 0, cores = 0;
  std::string solver;
  double value = 0, lower_bound = 0, time_s = 0;
  bool optimal = false;
  long long lower = 0, upper = 0;  // published
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string t; std::getline(in, t, sep);)
    if (!t.empty()) out.push_back(t);
  return out;
}

int usage(const char* why) {
  std::fprintf(stderr,
               "bench_stg: %s\nusage: bench_stg DIR [--sizes 50,100] [--cores 2,4,8,16] [--first SIZE=N]... [--time-limit-s 10]\n"
               "                 [--solvers heft,peft,anneal,bnb,milp] [--csv FILE]\n",
               why);
  return 2;
}

bool hit(const Row& r) { return r.value <= double(r.upper) + 1e-9; }
double gap(const Row& r) { return (r.value - double(r.upper)) / double(r.upper); }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage("no folder given");
  fs::path dir = argv[1];
  std::vector<int> sizes{50, 100}, cores{2, 4, 8, 16};
  std::map<int, int> first;
  double limit = 10;
  std::vector<std::string> solvers{"heft", "peft", "anneal", "bnb", "milp"};
  std::string csv;
  for (int k = 2; k < argc; ++k) {
    std::string a = argv[k];
    if (k + 1 >= argc) return usage(("missing value after " + a).c_str());
    std::string v = argv[++k];
    try {
      if (a == "--sizes") {
        sizes.clear();
        for (const auto& x : split(v, ',')) sizes.push_back(std::stoi(x));
      } else if (a == "--cores") {
        cores.clear();
        for (const auto& x : split(v, ',')) cores.push_back(std::stoi(x));
      } else if (a == "--first") {
        auto eq = v.find('=');
        if (eq == std::string::npos) return usage("--first SIZE=N");
        first[std::stoi(v.substr(0, eq))] = std::stoi(v.substr(eq + 1));
      } else if (a == "--time-limit-s") {
        limit = std::stod(v);
      } else if (a == "--solvers") {
        solvers = split(v, ',');
      } else if (a == "--csv") {
        csv = v;
      } else {
        return usage(("unknown option " + a).c_str());
      }
    } catch (const std::exception&) {
      return usage(("bad value \"" + v + "\" for " + a).c_str());
    }
  }
  // The optimum table.
  std::map<std::pair<std::string, int>, std::pair<long long, long long>> opt;
  try {
    std::istringstream in(read_text_file(dir / "optima.csv"));
    std::string line;
    std::getline(in, line);  // header
    int lineno = 1;
    while (std::getline(in, line)) {
      ++lineno;
      auto f = split(line, ',');
      if (f.empty()) continue;
      if (f.size() != 4) throw InputError(fmt::format("{}:{}", (dir / "optima.csv").string(), lineno), line, "file,cores,lower,upper");
      opt[{f[0], std::stoi(f[1])}] = {std::stoll(f[2]), std::stoll(f[3])};
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_stg: %s\n", e.what());
    return 2;
  }

  std::vector<Row> rows;
  std::vector<std::string> problems;
  auto t_all = std::chrono::steady_clock::now();
  for (int size : sizes) {
    std::vector<std::string> files;
    for (const auto& [key, v] : opt)
      if (key.first.rfind(std::to_string(size) + "/", 0) == 0 && key.second == cores.front()) files.push_back(key.first);
    std::sort(files.begin(), files.end());
    if (first.count(size) && int(files.size()) > first[size]) files.resize(std::size_t(first[size]));
    for (const auto& file : files) {
      for (int c : cores) {
        auto it = opt.find({file, c});
        if (it == opt.end()) continue;
        StgInstance inst;
        try {
          inst = load_stg((dir / file).string(), c);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "bench_stg: %s\n", e.what());
          return 2;
        }
        BuildOptions bo;
        bo.graph_where = bo.profile_where = (dir / file).string();
        Problem p = build_problem(inst.graph, inst.profile, inst.platform, bo);
        Row best;
        for (const auto& name : solvers) {
          Options o;
          o.solver = name;
          o.model = Model::Async;
          o.objective = Objective::Latency;
          o.time_limit_s = limit;
          auto t0 = std::chrono::steady_clock::now();
          Summary s = solve(p, o);
          double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          Row r{file, size, c, name, s.objective_value, s.lower_bound.value_or(0), t, s.optimal, it->second.first, it->second.second};
          rows.push_back(r);
          std::fprintf(stderr, "%-18s %2d %-7s %6.0f %s lb %6.0f  %7.3f s  published %lld%s\n", file.c_str(), c, name.c_str(), r.value,
                       r.optimal ? "proven" : "      ", r.lower_bound, t, r.upper,
                       r.lower == r.upper ? "" : fmt::format(" (open, >= {})", r.lower).c_str());
          if (r.optimal && (r.lower == r.upper ? r.value != double(r.upper) : r.value < double(r.lower)))
            problems.push_back(fmt::format("{} on {} cores: {} claims the optimum {} against the published {}", file, c, name, r.value,
                                           r.upper));
          if (r.value < double(r.lower) - 1e-9)
            problems.push_back(fmt::format("{} on {} cores: {} found {} below the published lower bound {}", file, c, name, r.value,
                                           r.lower));
          if (r.lower_bound > double(r.upper) + 1e-9)
            problems.push_back(fmt::format("{} on {} cores: {} bound {} above the published value {}", file, c, name, r.lower_bound,
                                           r.upper));
          if ((name == "bnb" || name == "milp") && t > limit + 1)
            problems.push_back(fmt::format("{} on {} cores: {} took {:.2f} s with a limit of {} s", file, c, name, t, limit));
          if (best.solver.empty() || r.value < best.value) {
            bool was = best.optimal;
            double lb = best.lower_bound;
            best = r;
            best.optimal = was || r.optimal;
            best.lower_bound = std::max(lb, r.lower_bound);
          } else {
            best.optimal = best.optimal || (r.optimal && r.value <= best.value);
            best.lower_bound = std::max(best.lower_bound, r.lower_bound);
          }
        }
        best.solver = "best";
        // Proven: some solver's bound reaches the best value (one solver's bound, another's schedule).
        best.optimal = best.optimal || bound_reaches(best.lower_bound, best.value);
        best.time_s = 0;
        rows.push_back(best);
      }
    }
  }
  double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_all).count();

  if (!csv.empty()) {
    std::string out = "file,cores,solver,value,optimal,lower_bound,time_s,published_lower,published_upper\n";
    for (const auto& r : rows)
      out += fmt::format("{},{},{},{},{},{},{:.3f},{},{}\n", r.file, r.cores, r.solver, r.value, r.optimal ? 1 : 0, r.lower_bound, r.time_s,
                         r.lower, r.upper);
    write_file_atomic(csv, out);
  }
  std::vector<std::string> order = solvers;
  order.push_back("best");
  std::printf("| tasks | cores | solver | instances | hits | mean gap | max gap | proven | mean time (s) | max time (s) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (int size : sizes)
    for (int c : cores)
      for (const auto& name : order) {
        int n = 0, hits = 0, proven = 0;
        double g = 0, gmax = 0, t = 0, tmax = 0;
        for (const auto& r : rows) {
          if (r.size != size || r.cores != c || r.solver != name) continue;
          ++n;
          hits += hit(r);
          proven += r.optimal;
          g += std::max(0.0, gap(r));
          gmax = std::max(gmax, gap(r));
          t += r.time_s;
          tmax = std::max(tmax, r.time_s);
        }
        if (!n) continue;
        std::string tm = name == "best" ? "" : fmt::format("{:.3f}", t / n), tx = name == "best" ? "" : fmt::format("{:.3f}", tmax);
        std::printf("| %d | %d | %s | %d | %d | %.2f %% | %.2f %% | %d | %s | %s |\n", size, c, name.c_str(), n, hits, 100 * g / n,
                    100 * gmax, proven, tm.c_str(), tx.c_str());
      }
  std::printf("\n%zu runs in %.0f s; time limit %.0f s per exact solver and instance\n", rows.size(), total, limit);
  if (problems.empty()) std::printf("no claimed optimum differs from the published one; no limit overrun by more than 1 s\n");
  for (const auto& s : problems) std::printf("PROBLEM: %s\n", s.c_str());
  return problems.empty() ? 0 : 1;
}
