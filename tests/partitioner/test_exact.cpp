// Exact solvers against the independent brute force of helpers.hpp, on hundreds of random small
// problems (sync and async, pins, unified memory, several unit kinds); heuristics never beat a
// proven optimum and their schedules pass the checker (finish_summary checks every schedule).
#include <gtest/gtest.h>

#include <chrono>

#include "tests/partitioner/helpers.hpp"

namespace adequa::partition::test {

static void expect_same(double got, double want, const std::string& what) {
  EXPECT_NEAR(got, want, 1e-6 * std::max(1.0, std::abs(want))) << what;
}

TEST(ExactVsBruteForce, SyncLatencyAndEnergy) {
  std::mt19937 rng(11);
  int checked = 0;
  for (int k = 0; k < 300; ++k) {
    int config = k % 5, n = 2 + k % 7;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, config, true, k % 3 == 0, k % 2 == 0, &pins);
    Problem p = problem_of(in, pins);
    Reference ref = brute_force(in, pins, kInf, false);
    std::string tag = "instance " + std::to_string(k) + " config " + std::to_string(config);
    for (Objective obj : {Objective::Latency, Objective::Energy}) {
      double want = obj == Objective::Latency ? ref.sync_latency : ref.sync_energy;
      Summary ex = solve(p, options("exhaustive", Model::Sync, obj));
      EXPECT_TRUE(ex.optimal) << tag;
      expect_same(ex.objective_value, want, tag + " exhaustive " + to_string(obj));
      if (p.num_spaces() <= 2) {
        Summary mc = solve(p, options("mincut", Model::Sync, obj));
        EXPECT_TRUE(mc.optimal);
        expect_same(mc.objective_value, want, tag + " mincut " + to_string(obj));
        ASSERT_TRUE(mc.lower_bound.has_value());
        expect_same(*mc.lower_bound, mc.objective_value, tag + " cut value = objective");
      }
      for (const char* h : {"heft", "peft", "anneal"}) {
        Summary s = solve(p, options(h, Model::Sync, obj));
        EXPECT_GE(s.objective_value, want - 1e-6 * std::max(1.0, want)) << tag << " " << h;
      }
    }
    ++checked;
  }
  EXPECT_EQ(checked, 300);
}

TEST(ExactVsBruteForce, SyncUnderDeadline) {
  std::mt19937 rng(12);
  for (int k = 0; k < 60; ++k) {
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, 3 + k % 5, k % 5, true, false, false, &pins);
    Problem p = problem_of(in, pins);
    Reference free = brute_force(in, pins, kInf, false);
    double D = free.sync_latency * 1.15;  // some mappings miss it
    Reference ref = brute_force(in, pins, D, false);
    Options o = options("exhaustive", Model::Sync, Objective::Energy);
    o.deadline_ms = D;
    Summary s = solve(p, o);
    ASSERT_TRUE(s.feasible);
    expect_same(s.objective_value, ref.sync_energy, "deadline energy " + std::to_string(k));
    EXPECT_LE(s.eval.worst_latency_ms, D * (1 + 1e-9));
  }
}

TEST(ExactVsBruteForce, AsyncLatency) {
  std::mt19937 rng(21);
  for (int k = 0; k < 150; ++k) {
    int config = k % 5, n = 2 + k % 4;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, config, true, false, false, &pins);
    Problem p = problem_of(in, pins);
    Reference ref = brute_force(in, pins);
    std::string tag = "instance " + std::to_string(k) + " config " + std::to_string(config);
    for (const char* e : {"exhaustive", "bnb", "milp"}) {
      Summary s = solve(p, options(e, Model::Async, Objective::Latency));
      EXPECT_TRUE(s.optimal) << tag << " " << e << ": " << s.message;
      expect_same(s.objective_value, ref.async_latency, tag + " " + e);
    }
    for (const char* h : {"heft", "peft", "anneal"}) {
      Summary s = solve(p, options(h, Model::Async, Objective::Latency));
      EXPECT_FALSE(s.optimal);
      EXPECT_GE(s.objective_value, ref.async_latency - 1e-6 * std::max(1.0, ref.async_latency)) << tag << " " << h;
    }
  }
}

TEST(ExactVsBruteForce, AsyncPeriodWithRecurrences) {
  std::mt19937 rng(31);
  for (int k = 0; k < 100; ++k) {
    int config = k % 5, n = 2 + k % 4;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, config, true, true, true, &pins);
    Problem p = problem_of(in, pins);
    Reference ref = brute_force(in, pins);
    std::string tag = "instance " + std::to_string(k) + " config " + std::to_string(config);
    for (const char* e : {"exhaustive", "bnb", "milp"}) {
      Summary s = solve(p, options(e, Model::Async, Objective::Period));
      EXPECT_TRUE(s.optimal) << tag << " " << e << ": " << s.message;
      expect_same(s.objective_value, ref.async_period, tag + " " + e);
    }
    Summary a = solve(p, options("anneal", Model::Async, Objective::Period));
    EXPECT_GE(a.objective_value, ref.async_period - 1e-6 * std::max(1.0, ref.async_period)) << tag;
  }
}

TEST(ExactVsBruteForce, AsyncEnergyUnderDeadline) {
  std::mt19937 rng(41);
  int feasible = 0;
  for (int k = 0; k < 80; ++k) {
    int config = k % 5, n = 2 + k % 4;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, config, true, false, true, &pins);
    Problem p = problem_of(in, pins);
    Reference free = brute_force(in, pins);
    double D = free.async_latency * 1.2;
    Reference ref = brute_force(in, pins, D);
    std::string tag = "instance " + std::to_string(k) + " config " + std::to_string(config);
    for (const char* e : {"exhaustive", "bnb", "milp"}) {
      Options o = options(e, Model::Async, Objective::Energy);
      o.deadline_ms = D;
      Summary s = solve(p, o);
      ASSERT_TRUE(s.feasible) << tag << " " << e;
      EXPECT_TRUE(s.optimal) << tag << " " << e << ": " << s.message;
      expect_same(s.objective_value, ref.async_energy, tag + " " + e);
      EXPECT_LE(s.eval.worst_latency_ms, D * (1 + 1e-9));
    }
    ++feasible;
  }
  EXPECT_EQ(feasible, 80);
}

// bnb's bounds and dominance rules on platforms that are not identical units (ScheduleSearch: the
// fractional load bound by tail, the start floor, the dominance memo) against exhaustive on
// random async problems of 7-9 blocks on three units: two identical cpus + gpu in another space,
// cpu + cpu pool + gpu, and three kinds in three spaces, with transfers and (every other one)
// pins (milp too on the 7-block ones). The root bound (makespan_lower_bound, also milp's cut on C_max) never exceeds the optimum.
TEST(BnbVsExhaustive, HeterogeneousAsyncLatency) {
  std::mt19937 rng(61);
  const int configs[3] = {1, 4, 3};
  int bound_tight = 0, total = 0;
  for (int k = 0; k < 240; ++k) {
    int config = configs[k % 3], n = 7 + k % 3;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, config, k % 2 == 0, false, false, &pins);
    Problem p = problem_of(in, pins);
    std::string tag = "instance " + std::to_string(k) + " config " + std::to_string(config) + " blocks " + std::to_string(n);
    Summary ex = solve(p, options("exhaustive", Model::Async, Objective::Latency));
    ASSERT_TRUE(ex.optimal) << tag << ": " << ex.message;
    Summary bb = solve(p, options("bnb", Model::Async, Objective::Latency));
    EXPECT_TRUE(bb.optimal) << tag << ": " << bb.message;
    expect_same(bb.objective_value, ex.objective_value, tag + " bnb");
    double lb = makespan_lower_bound(p, options("bnb", Model::Async, Objective::Latency));
    EXPECT_LE(lb, ex.objective_value + 1e-6 * std::max(1.0, ex.objective_value)) << tag;
    bound_tight += lb >= ex.objective_value - 1e-6;
    ++total;
    if (n <= 7) {
      Summary mi = solve(p, options("milp", Model::Async, Objective::Latency));
      EXPECT_TRUE(mi.optimal) << tag << ": " << mi.message;
      expect_same(mi.objective_value, ex.objective_value, tag + " milp");
    }
  }
  EXPECT_EQ(total, 240);
  RecordProperty("root_bound_equals_optimum", bound_tight);
}

// The benchmark's problem in small (bench/bench_partitioner.cpp's layered graphs: layers of 3,
// each block fed by 1-3 blocks of the two layers before, 2 identical cpus + 1 gpu in another space,
// transfers of up to 2 MB) at 11-12 blocks, 24 seeds.
TEST(BnbVsExhaustive, LayeredTwoCpusAndAGpu) {
  for (unsigned seed = 1; seed <= 24; ++seed) {
    std::mt19937 rng(seed);
    int n = 11 + int(seed % 2), width = 3;
    std::uniform_real_distribution<double> t(0.1, 10), u01(0, 1);
    Instance in;
    in.g.name = "layered";
    for (int c = 0; c < 2; ++c) in.plat.units.push_back({"cpu" + std::to_string(c), "cpu", "host", 1, 10, 1, json::object()});
    in.plat.units.push_back({"gpu0", "gpu", "dev", 1, 30, 3, json::object()});
    in.plat.links = {{"host", "dev", 10, 3}, {"dev", "host", 10, 3}};
    for (int i = 0; i < n; ++i) {
      BlockSpec b;
      b.id = "B" + std::to_string(i);
      b.kinds = {"cpu", "gpu"};
      in.g.add_block(b);
      in.prof.blocks[b.id].time_ms["cpu"].mean = t(rng);
      in.prof.blocks[b.id].time_ms["gpu"].mean = t(rng) * 0.5;
    }
    for (int i = width; i < n; ++i) {
      int layer = i / width, lo = std::max(0, (layer - 2) * width), hi = layer * width - 1;
      int np = 1 + int(u01(rng) * 3);
      std::vector<int> seen;
      for (int k = 0; k < np; ++k) {
        int pr = std::uniform_int_distribution<int>(lo, hi)(rng);
        if (std::find(seen.begin(), seen.end(), pr) != seen.end()) continue;
        seen.push_back(pr);
        in.g.connect("B" + std::to_string(pr), "out", "B" + std::to_string(i), "in" + std::to_string(pr), std::uint64_t(u01(rng) * 2e6));
      }
    }
    Problem p = problem_of(in);
    std::string tag = "seed " + std::to_string(seed);
    Summary ex = solve(p, options("exhaustive", Model::Async, Objective::Latency));
    ASSERT_TRUE(ex.optimal) << tag << ": " << ex.message;
    Summary bb = solve(p, options("bnb", Model::Async, Objective::Latency));
    EXPECT_TRUE(bb.optimal) << tag << ": " << bb.message;
    expect_same(bb.objective_value, ex.objective_value, tag + " bnb");
    EXPECT_LE(makespan_lower_bound(p, options("bnb", Model::Async, Objective::Latency)),
              ex.objective_value + 1e-6 * std::max(1.0, ex.objective_value)) << tag;
  }
}

// bnb computes every child's bound at each node (quadratic in the blocks): its time limit still
// holds on a 100-block heterogeneous problem.
TEST(BnbLimits, TimeLimitHoldsOnAHundredHeterogeneousBlocks) {
  std::mt19937 rng(71);
  Instance in = random_instance(rng, 100, 1, false, false, false);
  Problem p = problem_of(in);
  Options o = options("bnb", Model::Async, Objective::Latency);
  o.time_limit_s = 1;
  auto t0 = std::chrono::steady_clock::now();
  Summary s = solve(p, o);
  double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(s.feasible);
  EXPECT_LT(took, 2.0) << s.message;
}

// mincut equals exhaustive on larger random graphs of 8-18 blocks (two memory spaces with one or
// two units each, and unified memory).
TEST(MincutVsExhaustive, RandomGraphsUpTo18Blocks) {
  std::mt19937 rng(51);
  int used_both = 0;
  const int configs[4] = {0, 1, 2, 4};
  for (int k = 0; k < 40; ++k) {
    int n = 8 + k % 11;
    std::vector<std::pair<std::string, std::string>> pins;
    Instance in = random_instance(rng, n, configs[k % 4], true, k % 2 == 0, true, &pins);
    Problem p = problem_of(in, pins);
    Summary ex = solve(p, options("exhaustive", Model::Sync, Objective::Latency));
    Summary mc = solve(p, options("mincut", Model::Sync, Objective::Latency));
    ASSERT_TRUE(ex.optimal);
    expect_same(mc.objective_value, ex.objective_value, "n=" + std::to_string(n));
    std::set<int> spaces;
    for (int u : ex.assignment) spaces.insert(p.space_of(u));
    used_both += spaces.size() > 1;
  }
  EXPECT_GT(used_both, 5);  // the cut does move blocks across memory spaces
}

}  // namespace adequa::partition::test
