// Golden examples of partitioning.md §10, the schedule checker, split fractions, callgrind
// estimates, STG import, bad inputs and determinism.
#include <gtest/gtest.h>

#include "harness/util/error.hpp"
#include "tests/partitioner/helpers.hpp"

namespace adequa::partition::test {

namespace {

// Every unit its own memory space; link cost = bytes (latency 0, 1e-6 GB/s = 1 byte per ms).
Instance heft_paper_example() {
  Instance in;
  const double cost[10][3] = {{14, 16, 9}, {13, 19, 18}, {11, 13, 19}, {13, 8, 17}, {12, 13, 10},
                              {13, 16, 9}, {7, 15, 11},  {5, 11, 14},  {18, 12, 20}, {21, 7, 16}};
  const int edges[15][3] = {{1, 2, 18}, {1, 3, 12}, {1, 4, 9},  {1, 5, 11}, {1, 6, 14}, {2, 8, 19}, {2, 9, 16}, {3, 7, 23},
                            {4, 8, 27}, {4, 9, 23}, {5, 9, 13}, {6, 8, 15}, {7, 10, 17}, {8, 10, 11}, {9, 10, 13}};
  for (int k = 0; k < 3; ++k) in.plat.units.push_back({"P" + std::to_string(k + 1), "p" + std::to_string(k + 1), "m" + std::to_string(k + 1), 1, 0, 0, json::object()});
  for (int a = 1; a <= 3; ++a)
    for (int b = 1; b <= 3; ++b)
      if (a != b) in.plat.links.push_back({"m" + std::to_string(a), "m" + std::to_string(b), 0, 1e-6});
  for (int i = 0; i < 10; ++i) {
    BlockSpec b;
    b.id = "T" + std::to_string(i + 1);
    b.kinds = {"p1", "p2", "p3"};
    in.g.add_block(b);
    BlockProfile bp;
    for (int k = 0; k < 3; ++k) bp.time_ms["p" + std::to_string(k + 1)].mean = cost[i][k];
    in.prof.blocks[b.id] = bp;
  }
  for (const auto& e : edges)
    in.g.connect("T" + std::to_string(e[0]), "to" + std::to_string(e[1]), "T" + std::to_string(e[1]), "from" + std::to_string(e[0]), std::uint64_t(e[2]));
  return in;
}

// §10 lookahead: chain 1 -> 2, c1 = 1, g1 = 2, c2 = 20, g2 = 1, copies 10 ms each way.
Instance lookahead_example() {
  Instance in;
  in.plat.units.push_back({"cpu0", "cpu", "host", 1, 0, 0, json::object()});
  in.plat.units.push_back({"gpu0", "gpu", "dev", 1, 0, 0, json::object()});
  in.plat.links.push_back({"host", "dev", 10000, 1});
  in.plat.links.push_back({"dev", "host", 10000, 1});
  for (auto [id, c, g] : {std::tuple{"B1", 1.0, 2.0}, std::tuple{"B2", 20.0, 1.0}}) {
    BlockSpec b;
    b.id = id;
    b.kinds = {"cpu", "gpu"};
    in.g.add_block(b);
    in.prof.blocks[id].time_ms["cpu"].mean = c;
    in.prof.blocks[id].time_ms["gpu"].mean = g;
  }
  in.g.connect("B1", "out", "B2", "in", 0);
  return in;
}

}  // namespace

TEST(Heft, PaperExampleRanksAndMakespan80) {
  Instance in = heft_paper_example();
  Problem p = problem_of(in);
  auto r = upward_rank(p);
  const double want[10] = {108, 77, 80, 80, 69, 63.333333, 42.666667, 35.666667, 44.333333, 14.666667};
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(r[i], want[i], 1e-5) << "rank_u of task " << i + 1;
  Summary s = solve(p, options("heft", Model::Async, Objective::Latency));
  EXPECT_DOUBLE_EQ(s.objective_value, 80.0);
  EXPECT_TRUE(check_schedule(p, s.assignment, Model::Async, s.schedule).empty());
  // The exact solvers can only do as well or better.
  Summary pe = solve(p, options("peft", Model::Async, Objective::Latency));
  Options bo = options("bnb", Model::Async, Objective::Latency);
  Summary b = solve(p, bo);
  EXPECT_TRUE(b.optimal) << b.message;
  EXPECT_LE(b.objective_value, 80.0);
  EXPECT_LE(b.objective_value, pe.objective_value);
  Summary m = solve(p, options("milp", Model::Async, Objective::Latency));
  EXPECT_TRUE(m.optimal) << m.message;
  EXPECT_NEAR(m.objective_value, b.objective_value, 1e-6);
}

TEST(Peft, LookaheadExample) {
  Problem p = problem_of(lookahead_example());
  Summary h = solve(p, options("heft", Model::Async, Objective::Latency));
  EXPECT_DOUBLE_EQ(h.objective_value, 12.0);
  EXPECT_EQ(p.units[h.assignment[0]].id, "cpu0");
  EXPECT_EQ(p.units[h.assignment[1]].id, "gpu0");
  Summary pf = solve(p, options("peft", Model::Async, Objective::Latency));
  EXPECT_DOUBLE_EQ(pf.objective_value, 3.0);
  EXPECT_EQ(p.units[pf.assignment[0]].id, "gpu0");
  Summary mc = solve(p, options("mincut", Model::Sync, Objective::Latency));
  EXPECT_NEAR(mc.objective_value, 3.0, 1e-9);
  Summary mi = solve(p, options("milp", Model::Async, Objective::Latency));
  EXPECT_NEAR(mi.objective_value, 3.0, 1e-9);
  EXPECT_TRUE(mi.optimal);
  // The root lower bound of B&B never exceeds the optimum (§10 ordering of objectives).
  Summary b = solve(p, options("bnb", Model::Async, Objective::Latency));
  ASSERT_TRUE(b.lower_bound.has_value());
  EXPECT_LE(*b.lower_bound, b.objective_value + 1e-9);
}

TEST(Timeline, InsertionFitsIntoAnEarlierGap) {
  Timeline t;
  t.insert(0, 5);
  t.insert(10, 20);
  EXPECT_DOUBLE_EQ(t.earliest(2, 4, true), 5);
  EXPECT_DOUBLE_EQ(t.earliest(2, 6, true), 20);
  EXPECT_DOUBLE_EQ(t.earliest(2, 4, false), 20);
  EXPECT_DOUBLE_EQ(t.earliest(25, 1, true), 25);
  EXPECT_DOUBLE_EQ(t.earliest(6, 4, true), 6);
}

TEST(Checker, RejectsBrokenSchedules) {
  Problem p = problem_of(lookahead_example());
  Assignment a{0, 1};
  Schedule s = async_schedule(p, a, p.topo, true);
  ASSERT_TRUE(check_schedule(p, a, Model::Async, s).empty());
  Schedule early = s;
  early.tasks[1].start -= 5, early.tasks[1].end -= 5;  // starts before the copy arrives
  EXPECT_FALSE(check_schedule(p, a, Model::Async, early).empty());
  Schedule no_copy = s;
  no_copy.transfers.clear();
  EXPECT_FALSE(check_schedule(p, a, Model::Async, no_copy).empty());
  Schedule short_block = s;
  short_block.tasks[0].end -= 0.5;
  EXPECT_FALSE(check_schedule(p, a, Model::Async, short_block).empty());
  // Two blocks on one unit at once.
  Assignment same{0, 0};
  Schedule ov = async_schedule(p, same, p.topo, true);
  ov.tasks[1].start = 0.5, ov.tasks[1].end = 20.5;
  EXPECT_FALSE(check_schedule(p, same, Model::Async, ov).empty());
  // Sync: one thread, so an async overlap of copy and block is invalid there.
  Schedule sy = sync_schedule(p, a);
  EXPECT_TRUE(check_schedule(p, a, Model::Sync, sy).empty());
  EXPECT_NEAR(sy.makespan, 1 + 10 + 1, 1e-12);
}

TEST(Split, NloptMatchesClosedForm) {
  // §6.5: f* = clamp((c - L) / (c + g + tau), 0, 1).
  for (auto [c, g, L, tau] : {std::tuple{10.0, 2.0, 1.0, 2.0}, std::tuple{5.0, 5.0, 0.5, 0.0}, std::tuple{1.0, 3.0, 2.0, 1.0}}) {
    auto [f, t] = optimise_split(c, g, L, tau);
    double fs = std::clamp((c - L) / (c + g + tau), 0.0, 1.0);
    double ts = std::max((1 - fs) * c, L + fs * (g + tau));
    EXPECT_NEAR(t, ts, 1e-6 * std::max(1.0, ts));
    if (c > L) {
      EXPECT_NEAR(f, fs, 1e-4);
    } else {
      EXPECT_EQ(f, 0.0);
    }
  }
}

TEST(Split, SplittableBlockGetsAFractionInTheMapping) {
  Instance in = lookahead_example();
  in.g.blocks[1].splittable = true;
  in.plat.links = {{"host", "dev", 100, 10}, {"dev", "host", 100, 10}};
  in.g.blocks[1].kinds = {"cpu", "gpu"};
  Problem p = problem_of(in);
  ASSERT_GE(p.split[1][0].host_unit, 0);
  EXPECT_GT(p.split[1][0].fraction, 0.5);
  EXPECT_LT(p.w[1][0], 20.0);
  Options o = options("exhaustive", Model::Sync, Objective::Latency);
  Summary s;
  s.solver = "given";
  s.assignment = {0, 0};
  finish_summary(p, o, s);
  json j = mapping_json(p, s, o, json::object());
  ASSERT_TRUE(j["split"].contains("B2"));
  EXPECT_NEAR(j["split"]["B2"]["gpu0"].get<double>() + j["split"]["B2"]["cpu0"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(s.eval.latency_ms, 1 + p.w[1][0], 1e-12);
}

TEST(Estimate, CallgrindEventsGiveFlaggedTimes) {
  Instance in;
  in.plat.units.push_back({"cpu0", "cpu", "host", 1, 0, 0, json::object()});
  in.plat.units.push_back({"gpu0", "gpu", "dev", 1, 0, 0, json::object()});
  in.plat.links = {{"host", "dev", 10, 5}, {"dev", "host", 10, 5}};
  for (auto [id, ir, t] : {std::tuple{"A", 2000000ull, 2.0}, std::tuple{"B", 4000000ull, 4.0}, std::tuple{"C", 3000000ull, -1.0}}) {
    BlockSpec b;
    b.id = id;
    b.kinds = {"cpu", "gpu"};
    in.g.add_block(b);
    in.prof.blocks[id].events["Ir"] = ir;
    if (t >= 0) in.prof.blocks[id].time_ms["cpu"].mean = t;
    in.prof.blocks[id].time_ms["gpu"].mean = 50;
  }
  auto f = fit_ms_per_instruction(in.prof);
  EXPECT_NEAR(f.at("cpu"), 1e-6, 1e-12);
  Problem p = problem_of(in);
  EXPECT_NEAR(p.w[2][0], 3.0, 1e-9);
  EXPECT_TRUE(p.estimated[2][0]);
  EXPECT_FALSE(p.estimated[0][0]);
  EXPECT_FALSE(p.estimated[2][1]);  // accelerator costs are never estimated
  Options o = options("mincut", Model::Sync, Objective::Latency);
  Summary s = solve(p, o);
  json j = mapping_json(p, s, o, json::object());
  ASSERT_EQ(j["estimated"].size(), 1u);
  EXPECT_EQ(j["estimated"][0]["block"], "C");
}

TEST(Stg, ParsesAndSolvesOnIdenticalCores) {
  std::string text = "3\n 0 0 0\n 1 4 1 0\n 2 3 1 0\n 3 5 2 1 2\n 4 0 1 3\n# a comment\n# more\n";
  StgInstance st = parse_stg(text, "tiny.stg", 2);
  EXPECT_EQ(st.graph.blocks.size(), 5u);
  Problem p = build_problem(st.graph, st.profile, st.platform);
  for (const char* s : {"exhaustive", "bnb", "milp", "heft", "peft"}) {
    Summary r = solve(p, options(s, Model::Async, Objective::Latency));
    EXPECT_NEAR(r.objective_value, 9.0, 1e-9) << s;
  }
  EXPECT_THROW(parse_stg("2\n 0 0 0\n 1 4 1 0\n", "bad.stg", 2), InputError);
  EXPECT_THROW(parse_stg("1\n 0 0 0\n 1 4 1 5\n 2 0 1 1\n", "bad.stg", 2), InputError);
}

static std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(BadInput, MessagesNameTheBlockUnitOrKey) {
  Instance base = lookahead_example();
  {
    Instance in = base;
    in.prof.blocks.erase("B2");
    EXPECT_NE(error_of([&] { problem_of(in); }).find("no entry for block \"B2\""), std::string::npos);
  }
  {
    Instance in = base;
    in.prof.blocks["Ghost"].time_ms["cpu"].mean = 1;
    EXPECT_NE(error_of([&] { problem_of(in); }).find("Ghost"), std::string::npos);
  }
  {
    Instance in = base;
    in.g.blocks[0].kinds = {"fpga"};
    std::string m = error_of([&] { problem_of(in); });
    EXPECT_NE(m.find("block B1"), std::string::npos) << m;
    EXPECT_NE(m.find("no unit of the platform can run it"), std::string::npos) << m;
  }
  {
    Instance in = base;
    in.plat.links.pop_back();
    std::string m = error_of([&] { problem_of(in); });
    EXPECT_NE(m.find("units["), std::string::npos) << m;
    EXPECT_NE(m.find("no link from \"dev\" to \"host\""), std::string::npos) << m;
  }
  {
    Instance in = base;
    in.prof.blocks["B1"].time_ms["cpu"].mean = -1;
    std::string m = error_of([&] { problem_of(in); });
    EXPECT_NE(m.find("blocks.B1.time_ms.cpu"), std::string::npos) << m;
  }
  {
    Instance in = base;
    in.prof.blocks["B2"] = BlockProfile{};
    std::string m = error_of([&] { problem_of(in); });
    EXPECT_NE(m.find("blocks.B2.time_ms"), std::string::npos) << m;
  }
  {
    std::string m = error_of([&] { problem_of(base, {{"B1", "tpu0"}}); });
    EXPECT_NE(m.find("--pin B1=tpu0"), std::string::npos) << m;
  }
  {
    Problem p = problem_of(base);
    Options o = options("exhaustive", Model::Sync, Objective::Latency);
    o.deadline_ms = 1.5;  // the fastest frame is 2 ms
    std::string m = error_of([&] { solve(p, o); });
    EXPECT_NE(m.find("--deadline-ms"), std::string::npos) << m;
    // Above the bound but still infeasible once copies count: exhaustive proves it.
    o.deadline_ms = 2.5;
    m = error_of([&] { solve(p, o); });
    EXPECT_NE(m.find("--deadline-ms"), std::string::npos) << m;
    o.solver = "nosuch";
    EXPECT_NE(error_of([&] { solve(p, o); }).find("unknown solver"), std::string::npos);
  }
}

TEST(Determinism, SameInputsGiveIdenticalMappingJson) {
  std::mt19937 rng(5);
  std::vector<std::pair<std::string, std::string>> pins;
  Instance in = random_instance(rng, 8, 1, false, true, true, &pins);
  for (const char* s : {"heft", "peft", "anneal", "bnb", "milp"}) {
    Options o = options(s, Model::Async, Objective::Latency);
    std::string a = dump_pretty(mapping_json(problem_of(in), solve(problem_of(in), o), o, json::object()));
    std::string b = dump_pretty(mapping_json(problem_of(in), solve(problem_of(in), o), o, json::object()));
    EXPECT_EQ(a, b) << s;
  }
}

}  // namespace adequa::partition::test
