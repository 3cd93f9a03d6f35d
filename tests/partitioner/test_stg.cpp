// The STG's problem (issue 22): identical cores, no communication, async model. Small STG files
// whose optima the independent brute force of helpers.hpp computes, solved and proven by bnb and
// milp; bounds that meet the seed stop the search at once; a GLPK failure is a failure, and
// `--solver all` goes on after it; time limits and SIGTERM hold while the MILP is being built.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"
#include "tests/partitioner/helpers.hpp"

namespace fs = std::filesystem;

namespace adequa::partition::test {

namespace {

// A random STG text: n tasks with costs in [lo, hi] (step `step`), each with up to `max_preds`
// predecessors among the earlier ones; entry 0 and exit n + 1 of cost 0.
std::string random_stg(int n, unsigned seed, int lo, int hi, int max_preds, int step = 1) {
  std::mt19937 rng(seed);
  std::ostringstream o;
  o << n << "\n0 0 0\n";
  std::vector<char> has_succ(n + 1, 0);
  for (int i = 1; i <= n; ++i) {
    int k = std::uniform_int_distribution<int>(0, std::min(max_preds, i - 1))(rng);
    std::vector<int> preds;
    for (int j = 0; j < k; ++j) {
      int p = std::uniform_int_distribution<int>(1, i - 1)(rng);
      if (std::find(preds.begin(), preds.end(), p) == preds.end()) preds.push_back(p);
    }
    if (preds.empty()) preds.push_back(0);
    for (int p : preds) has_succ[p] = 1;
    int cost = lo + step * std::uniform_int_distribution<int>(0, (hi - lo) / step)(rng);
    o << i << " " << cost << " " << preds.size();
    for (int p : preds) o << " " << p;
    o << "\n";
  }
  std::vector<int> sinks;
  for (int i = 1; i <= n; ++i)
    if (!has_succ[i]) sinks.push_back(i);
  o << n + 1 << " 0 " << sinks.size();
  for (int s : sinks) o << " " << s;
  o << "\n";
  return o.str();
}

Instance stg_instance(const std::string& text, int cores) {
  StgInstance s = parse_stg(text, "test.stg", cores);
  return Instance{s.graph, s.profile, s.platform};
}

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("adequa-stg-test-" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

struct CliRun {
  int rc;
  std::string out, err;
  double seconds;  // from the start (or from the signal, when one was sent) to the exit
};

#ifndef ADEQUA_BINARY
#define ADEQUA_BINARY ""
#endif

// Runs `adequa partition ARGS` with `env` before it; with signal_after_s > 0, sends SIGTERM then.
CliRun run(const std::string& args, const std::string& env = "", double signal_after_s = 0) {
  fs::path d = temp_dir();
  std::string cmd = env + " " + ADEQUA_BINARY + " partition " + args + " >" + (d / "out.txt").string() + " 2>" + (d / "err.txt").string();
  auto t0 = std::chrono::steady_clock::now();
  int st = 0;
  if (signal_after_s > 0) {
    pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(signal_after_s));
    t0 = std::chrono::steady_clock::now();
    kill(pid, SIGTERM);
    waitpid(pid, &st, 0);
  } else {
    st = std::system(cmd.c_str());
  }
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_text_file(d / "out.txt"), read_text_file(d / "err.txt"), s};
}

Options stg_options(const std::string& solver, double limit = 30) {
  Options o = options(solver, Model::Async, Objective::Latency);
  o.time_limit_s = limit;
  return o;
}

void expect_same(double got, double want, const std::string& what) { EXPECT_NEAR(got, want, 1e-6 * std::max(1.0, std::abs(want))) << what; }

}  // namespace

// bnb (order-only search on identical units), milp and exhaustive against the brute force (all
// assignments x all orders) on small random STG graphs of 2-3 cores, integral costs with zeros
// (the dummy tasks) and fractional costs (the non-integral bound path). Where HEFT misses the
// optimum, the exact solvers still find and prove it.
TEST(StgExact, BnbAndMilpProveTheBruteForceOptimum) {
  int heft_missed = 0, bound_below = 0;
  for (unsigned k = 0; k < 120; ++k) {
    int n = 3 + int(k % 4), cores = 2 + int(k % 2);
    bool fractional = k % 3 == 2;
    Instance in = stg_instance(random_stg(n, 100 + k, k % 5 == 0 ? 0 : 1, 9, 2), cores);
    if (fractional)
      for (auto& [id, bp] : in.prof.blocks) bp.time_ms["cpu"].mean *= 0.37;
    Problem p = problem_of(in);
    ASSERT_TRUE(identical_units(p));
    Reference ref = brute_force(in, {});
    std::string tag = "instance " + std::to_string(k) + " (" + std::to_string(n) + " tasks, " + std::to_string(cores) + " cores)";
    Summary h = solve(p, stg_options("heft"));
    heft_missed += h.objective_value > ref.async_latency + 1e-6;
    bound_below += makespan_lower_bound(p, stg_options("bnb")) < ref.async_latency - 1e-6;
    EXPECT_LE(makespan_lower_bound(p, stg_options("bnb")), ref.async_latency + 1e-6) << tag;
    for (const char* e : {"bnb", "milp", "exhaustive"}) {
      Summary s = solve(p, stg_options(e));
      EXPECT_TRUE(s.optimal) << tag << " " << e << ": " << s.message;
      expect_same(s.objective_value, ref.async_latency, tag + " " + e);
      ASSERT_TRUE(s.lower_bound.has_value()) << tag << " " << e;
      if (std::string(e) != "exhaustive") expect_same(*s.lower_bound, s.objective_value, tag + " " + e + " bound = value");
    }
  }
  EXPECT_GE(heft_missed, 5);   // the searches had something to find
  EXPECT_GE(bound_below, 5);   // and something to prove beyond the root bound
}

// Larger graphs (8-11 blocks): bnb's order-only search on identical units against the generic
// schedule enumeration (exhaustive), which branches on units too.
TEST(StgExact, BnbEqualsExhaustiveOnLargerGraphs) {
  for (unsigned k = 0; k < 30; ++k) {
    int n = 6 + int(k % 4);
    Instance in = stg_instance(random_stg(n, 500 + k, 1, 12, 2), 2 + int(k % 2));
    Problem p = problem_of(in);
    Summary ex = solve(p, stg_options("exhaustive", 120));
    Summary b = solve(p, stg_options("bnb"));
    ASSERT_TRUE(ex.optimal) << k;
    EXPECT_TRUE(b.optimal) << k << ": " << b.message;
    expect_same(b.objective_value, ex.objective_value, "instance " + std::to_string(k));
  }
}

// A seed that already meets the root bound is optimal before any node: bnb visits none, milp
// builds no model, both say so; a bound met during the search ends it at that moment.
TEST(StgExact, BoundEqualToTheIncumbentStopsAtOnce) {
  // A chain of three tasks beside two independent ones: critical path 10 = ceil(19 / 2).
  std::string text = "5\n0 0 0\n1 3 1 0\n2 3 1 1\n3 4 1 2\n4 5 1 0\n5 4 1 0\n6 0 3 3 4 5\n";
  Problem p = problem_of(stg_instance(text, 2));
  EXPECT_DOUBLE_EQ(makespan_lower_bound(p, stg_options("bnb")), 10.0);
  Summary h = solve(p, stg_options("heft"));
  ASSERT_DOUBLE_EQ(h.objective_value, 10.0);
  Summary b = solve(p, stg_options("bnb"));
  EXPECT_TRUE(b.optimal);
  EXPECT_EQ(b.nodes, 0);
  EXPECT_NE(b.message.find("proven at the root"), std::string::npos) << b.message;
  ASSERT_TRUE(b.lower_bound.has_value());
  EXPECT_DOUBLE_EQ(*b.lower_bound, 10.0);
  Summary m = solve(p, stg_options("milp"));
  EXPECT_TRUE(m.optimal);
  EXPECT_EQ(m.nodes, 0);
  EXPECT_NE(m.message.find("no model needed"), std::string::npos) << m.message;

  // Instances where HEFT misses the root bound but some schedule meets it: the search stops when
  // it finds one, before exhausting the tree.
  int early = 0;
  for (unsigned k = 0; k < 200 && early < 3; ++k) {
    Problem q = problem_of(stg_instance(random_stg(14, 900 + k, 1, 9, 2), 3));
    double lb = makespan_lower_bound(q, stg_options("bnb"));
    if (solve(q, stg_options("heft")).objective_value <= lb) continue;
    Summary s = solve(q, stg_options("bnb"));
    ASSERT_TRUE(s.optimal) << s.message;
    if (s.objective_value > lb) continue;
    EXPECT_NE(s.message.find("stopped when the bound met the incumbent"), std::string::npos) << s.message;
    ++early;
  }
  EXPECT_EQ(early, 3);
}

// ADEQUA_MILP_FAULT replaces GLPK's return code: the result is a solver failure with GLPK's code
// and the seed's schedule, never an interrupt.
TEST(StgMilpFailure, GlpkErrorIsAFailureWithTheSeedKept) {
  // Even costs and an odd half of the total work: ceil(W / 2) is out of reach, so a model is built.
  std::string text = random_stg(12, 7, 2, 20, 2, 2);
  Problem p = problem_of(stg_instance(text, 2));
  for (const char* f : {"simplex:5", "intopt:5"}) {
    ::setenv("ADEQUA_MILP_FAULT", f, 1);
    Summary s = solve(p, stg_options("milp"));
    ::unsetenv("ADEQUA_MILP_FAULT");
    EXPECT_EQ(s.termination, Termination::Failed) << f << ": " << s.message;
    EXPECT_FALSE(s.optimal);
    EXPECT_TRUE(s.feasible);  // the seed's schedule, checked
    std::string want = std::string(f) == "simplex:5" ? "GLPK's simplex failed (code 5) at the root" : "glp_intopt code 5";
    EXPECT_NE(s.message.find(want), std::string::npos) << s.message;
    EXPECT_NE(s.message.find("best schedule so far from heft"), std::string::npos) << s.message;
    EXPECT_EQ(to_string(s.termination), "solver_failed");
  }
  Summary ok = solve(p, stg_options("milp"));
  EXPECT_NE(ok.termination, Termination::Failed) << ok.message;
}

// The command: --stg implies the async model (the STG's optima), a failed milp exits 1 without
// "interrupted", and `--solver all` runs every solver after it.
TEST(StgCli, AsyncByDefaultFailureIsNotAnInterruptAndAllGoesOn) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  std::string text = random_stg(6, 31, 1, 9, 2);
  std::ofstream(d / "small.stg") << text;
  Reference ref = brute_force(stg_instance(text, 2), {});
  for (const char* solver : {"bnb", "milp"}) {
    CliRun r = run("--stg " + (d / "small.stg").string() + " --cores 2 --solver " + solver + " --json");
    ASSERT_EQ(r.rc, 0) << r.err;
    json j = json::parse(r.out);
    EXPECT_EQ(j["model"], "async");
    EXPECT_TRUE(j["optimal"].get<bool>()) << solver;
    EXPECT_NEAR(j["objective_value"].get<double>(), ref.async_latency, 1e-9) << solver;
  }
  CliRun sync = run("--stg " + (d / "small.stg").string() + " --cores 2 --model sync --solver mincut");
  EXPECT_EQ(sync.rc, 0) << sync.err;
  EXPECT_NE(sync.err.find("--stg with --model sync"), std::string::npos) << sync.err;

  std::ofstream(d / "even.stg") << random_stg(12, 7, 2, 20, 2, 2);
  std::string args = "--stg " + (d / "even.stg").string() + " --cores 2";
  CliRun f = run(args + " --solver milp --out " + (d / "m.json").string(), "ADEQUA_MILP_FAULT=simplex:5");
  EXPECT_EQ(f.rc, 1) << f.err;
  EXPECT_EQ(f.err.find("interrupted"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("GLPK's simplex failed (code 5) at the root"), std::string::npos) << f.err;
  json m = json::parse(read_text_file(d / "m.json"));
  EXPECT_TRUE(m["solver_failed"].get<bool>());
  EXPECT_EQ(m["search"]["termination"], "solver_failed");
  EXPECT_FALSE(m.contains("interrupted"));

  CliRun all = run(args + " --solver all --json", "ADEQUA_MILP_FAULT=simplex:5");
  ASSERT_EQ(all.rc, 0) << all.err;
  json j = json::parse(all.out);
  EXPECT_FALSE(j.contains("interrupted"));
  std::vector<std::string> ran;
  for (const auto& row : j["rows"]) ran.push_back(row["solver"]);
  EXPECT_EQ(ran, (std::vector<std::string>{"exhaustive", "milp", "bnb", "heft", "peft", "anneal"}));
  ASSERT_EQ(j["rows"].size(), 6u);
  EXPECT_EQ(j["rows"][1]["search"]["termination"], "solver_failed");
  EXPECT_TRUE(j["rows"][2]["optimal"].get<bool>());  // bnb after the failed milp
}

// --time-limit-s 1 on a 100-task graph whose root bound is out of reach (even costs, odd half of
// the work): bnb and milp stop on time, with the limit said.
TEST(StgCli, TimeLimitHoldsOnAHundredTasks) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  std::string text;
  for (unsigned seed = 1;; ++seed) {
    text = random_stg(100, seed, 2, 30, 2, 2);
    Problem p = problem_of(stg_instance(text, 2));
    double w = 0;
    for (int i = 0; i < p.num_blocks(); ++i) w += p.w[i][0];
    if (int(w / 2) % 2 == 1) break;  // every unit's load is even: W / 2 cannot be met
  }
  std::ofstream(d / "t100.stg") << text;
  for (const char* solver : {"bnb", "milp"}) {
    CliRun r = run("--stg " + (d / "t100.stg").string() + " --cores 2 --solver " + solver + " --time-limit-s 1 --json");
    ASSERT_EQ(r.rc, 0) << r.err;
    json j = json::parse(r.out);
    EXPECT_EQ(j["search"]["termination"], "time_limit") << solver << ": " << j["search"]["message"];
    EXPECT_FALSE(j["optimal"].get<bool>());
    EXPECT_LT(r.seconds, 2.5) << solver;  // 1 s limit; process start, parsing and seeding besides
    std::printf("[ timing ] %s with --time-limit-s 1 on 100 tasks: %.2f s\n", solver, r.seconds);
  }
}

// SIGTERM while milp builds a model of millions of rows (2000 independent-ish tasks on 2 cores,
// root bound out of reach): the command stops within 2 s, keeps the seed marked interrupted.
TEST(StgCli, SigtermWhileBuildingTheModelStopsWithinTwoSeconds) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  std::string text;
  for (unsigned seed = 1;; ++seed) {
    text = random_stg(2000, seed, 2, 30, 1, 2);
    Problem p = problem_of(stg_instance(text, 2));
    double w = 0;
    for (int i = 0; i < p.num_blocks(); ++i) w += p.w[i][0];
    if (int(w / 2) % 2 == 1) break;
  }
  std::ofstream(d / "big.stg") << text;
  fs::path out = d / "big.json";
  CliRun r = run("--stg " + (d / "big.stg").string() + " --cores 2 --solver milp --time-limit-s 600 --json --out " + out.string(), "", 1.0);
  EXPECT_EQ(r.rc, 130) << r.err;
  EXPECT_LT(r.seconds, 2.0);
  std::printf("[ timing ] exit %.2f s after SIGTERM\n", r.seconds);
  json j = json::parse(r.out);
  EXPECT_NE(j["search"]["message"].get<std::string>().find("while building the model"), std::string::npos) << j["search"]["message"];
  EXPECT_TRUE(j["interrupted"].get<bool>());
  json m = json::parse(read_text_file(out));
  EXPECT_TRUE(m["interrupted"].get<bool>());
}

}  // namespace adequa::partition::test
