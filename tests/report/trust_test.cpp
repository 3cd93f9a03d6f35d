// A study whose conclusions can be trusted (issue 17): accuracy beside every timing and gates
// that mark a mapping INVALID (left out of every table, model and conclusion, and reproduce exits
// non-zero); the partitioner's mapping named when it is one of the fixed ones; the paper's
// mappings defined once; one solver policy.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <fmt/format.h>

#include "harness/graph/graph.hpp"
#include "harness/model/paper_mapping.hpp"
#include "harness/model/platform.hpp"
#include "harness/report/accuracy.hpp"
#include "harness/report/plan.hpp"
#include "harness/report/reproduce.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"
#include "partitioner/cost/problem.hpp"
#include "partitioner/solve/solver.hpp"

namespace fs = std::filesystem;
using adequa::json;
using namespace adequa::report;

namespace {

fs::path tmp(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_trust_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A mapping folder as run_session writes it: 3 complete runs of 4 frames of blocks A and B on
// `unit`, A taking a_ms (+ a little per run), with the algorithm's accuracy in summary.json.
void write_folder(const fs::path& dir, const std::string& mode, double a_ms, const std::string& unit, const json& metrics) {
  fs::create_directories(dir);
  std::string csv = "run,frame,block,unit,start_ns,end_ns,bytes,device_ns\n";
  json runs = json::array();
  std::int64_t t = 0;
  for (int r = 0; r < 3; ++r) {
    for (int f = 0; f < 4; ++f)
      for (const char* b : {"A", "B"}) {
        const double ms = (b[0] == 'A' ? a_ms : 1.0) + 0.01 * r + 0.001 * f;
        const std::int64_t d = std::int64_t(ms * 1e6);
        csv += fmt::format("{},{},{},{},{},{},,\n", r, f, b, unit, t, t + d);
        t += d + 1000;
      }
    runs.push_back({{"run", r}, {"status", "complete"}, {"frames_done", 4}, {"frames_planned", 4}});
  }
  json s = {{"format", "adequa.run/1"}, {"name", "t"},      {"mode", mode}, {"model", "sync"},
            {"runs_requested", 3},      {"frames", 4},      {"warmup", 0},  {"runs", runs},
            {"assignment", {{"A", unit}, {"B", unit}}},     {"metrics", metrics},
            {"units", {{unit, {{"kind", unit == "pool0" ? "cpu_pool" : "cpu"}, {"memory", "host"}}}}}};
  adequa::write_file_atomic(dir / "summary.json", adequa::dump_pretty(s));
  adequa::write_file_atomic(dir / "records.csv", csv);
}

Plan gated_plan() {
  json j = json::parse(R"({
    "format": "adequa.reproduce-plan/1",
    "studies": [{"id": "s", "algorithm": "x", "title": "Study S", "modes": ["cpu", "multicore", "partitioned"],
                 "accuracy": {"gates": [{"metric": "metrics.err", "label": "error %", "max": 1.0},
                                        {"metric": "metrics.loops_false", "label": "false loops", "max": 0},
                                        {"metric": "metrics.count", "label": "count"}]}}],
    "tables": [{"id": "Table T", "title": "S per block", "study": "s",
                "columns": [{"mode": "cpu", "label": "CPU"}, {"mode": "multicore", "label": "multi-core"}, {"mode": "partitioned", "label": "partitioned"}],
                "accelerations": [{"of": "multicore", "vs": "cpu", "label": "acc %"}],
                "rows": [{"label": "A", "group": "G", "blocks": ["A"]}, {"label": "B", "group": "G", "blocks": ["B"]}]}]
  })");
  return plan_from_json(j, "trust-plan.json", ADEQUA_SOURCE_DIR);
}

}  // namespace

TEST(StudyAccuracy, GatesReadKeyPathsAndNameWhatBrokeThem) {
  Study st = gated_plan().studies[0];
  AccuracyCheck ok = check_accuracy(json{{"metrics", {{"err", 0.4}, {"loops_false", 0}, {"count", 7}}}}, st);
  EXPECT_TRUE(ok.checked);
  EXPECT_TRUE(ok.valid);
  EXPECT_EQ(ok.text(), "error % 0.4, false loops 0, count 7");
  AccuracyCheck bad = check_accuracy(json{{"metrics", {{"err", 49.3}, {"loops_false", 2}}}}, st);
  EXPECT_FALSE(bad.valid);
  ASSERT_EQ(bad.failures.size(), 2u);  // count is shown only: missing is no failure
  EXPECT_EQ(bad.failures[0], "error % = 49.3 > 1");
  EXPECT_EQ(bad.failures[1], "false loops = 2 > 0");
  AccuracyCheck missing = check_accuracy(json{{"metrics", {{"loops_false", 0}}}}, st);
  EXPECT_FALSE(missing.valid);
  EXPECT_NE(missing.failures[0].find("missing from summary.json (metrics.err)"), std::string::npos);
  // A relative gate: the map no worse than 1.1 x dead reckoning + 0.05.
  json pj = json::parse(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "r", "algorithm": "ratslam",
      "accuracy": {"gates": [{"metric": "map_error_m", "label": "map error m", "max_of": "odometry_error_m", "factor": 1.1, "slack": 0.05}]}}]})");
  Study rs = plan_from_json(pj, "p.json", ADEQUA_SOURCE_DIR).studies[0];
  EXPECT_TRUE(check_accuracy(json{{"map_error_m", 0.33}, {"odometry_error_m", 3.1}}, rs).valid);
  AccuracyCheck worse = check_accuracy(json{{"map_error_m", 5.0}, {"odometry_error_m", 3.0}}, rs);
  ASSERT_FALSE(worse.valid);
  EXPECT_EQ(worse.failures[0], "map error m = 5 > 1.1 × odometry_error_m + 0.05 = 3.35");
  // A gate needs a bound or is shown only; unknown keys are refused.
  json bad_plan = pj;
  bad_plan["studies"][0]["accuracy"]["gates"][0]["maxx"] = 1;
  EXPECT_THROW(plan_from_json(bad_plan, "p.json", ADEQUA_SOURCE_DIR), adequa::InputError);
}

TEST(StudyAccuracy, AnInvalidMappingIsInNoTableAndTheReportSaysSo) {
  const fs::path out = tmp("invalid");
  const json good = {{"err", 0.2}, {"loops_false", 0}, {"count", 5}};
  write_folder(out / "s" / "cpu", "cpu", 2.0, "cpu0", good);
  // The multi-core mapping diverged: a timing that is not a result.
  write_folder(out / "s" / "multicore", "multicore", 1.0, "pool0", {{"err", 49.3}, {"loops_false", 2}, {"count", 5}});
  write_folder(out / "s" / "partitioned", "partitioned", 2.0, "cpu0", good);
  ReproduceResult r = write_report(gated_plan(), adequa::Platform::local_default(false), out, json::object());
  ASSERT_EQ(r.invalid.size(), 1u);
  EXPECT_NE(r.invalid[0].find("s/multicore: accuracy gate broken: error % = 49.3 > 1; false loops = 2 > 0"), std::string::npos) << r.invalid[0];
  const std::string md = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md.find("This reproduction did not pass its own checks"), std::string::npos);
  EXPECT_NE(md.find("| multicore | **INVALID** |"), std::string::npos) << md;
  EXPECT_NE(md.find("error % 0.2, false loops 0, count 5"), std::string::npos);  // accuracy beside the timing
  EXPECT_NE(md.find("INVALID mappings, left out of every conclusion below: multicore"), std::string::npos);
  // No cell, no acceleration of the invalid column.
  json t = adequa::load_json_file(out / "tables" / "table-t.json");
  for (const auto& row : t["rows"]) {
    for (const auto& c : row["cells"]) {
      if (c["column"] == "multicore") {
        EXPECT_FALSE(c["available"].get<bool>());
      }
    }
    EXPECT_FALSE(row["accelerations"][0]["available"].get<bool>());
  }
  EXPECT_NE(t["columns"][1]["status"].get<std::string>().find("INVALID"), std::string::npos);
  EXPECT_EQ(r.summary["studies"]["s"]["mappings"]["multicore"]["accuracy"]["valid"], false);
}

TEST(StudyAccuracy, MappingsOfOneAlgorithmMustAgree) {
  Study st = gated_plan().studies[0];
  std::map<std::string, AccuracyCheck> by = {{"cpu", check_accuracy(json{{"metrics", {{"err", 0.2}, {"loops_false", 0}, {"count", 5}}}}, st)},
                                             {"multicore", check_accuracy(json{{"metrics", {{"err", 0.2}, {"loops_false", 0}, {"count", 5}}}}, st)},
                                             {"accel", check_accuracy(json{{"metrics", {{"err", 0.5}, {"loops_false", 0}, {"count", 5}}}}, st)}};
  auto notes = accuracy_disagreements(by, st);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("error % is 0.5 under the accel mapping and 0.2 under cpu"), std::string::npos) << notes[0];
}

TEST(StudyComparison, PartitionerChoosingTheCpuMappingIsOneResultNotTwo) {
  const fs::path out = tmp("same");
  const json good = {{"err", 0.2}, {"loops_false", 0}, {"count", 5}};
  write_folder(out / "s" / "cpu", "cpu", 2.0, "cpu0", good);
  write_folder(out / "s" / "multicore", "multicore", 2.0, "pool0", good);
  write_folder(out / "s" / "partitioned", "partitioned", 2.0, "cpu0", good);
  ReproduceResult r = write_report(gated_plan(), adequa::Platform::local_default(false), out, json::object());
  EXPECT_TRUE(r.invalid.empty());
  EXPECT_EQ(r.summary["studies"]["s"]["partitioned_equals"], "cpu");
  const std::string md = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md.find("The partitioner chose the cpu mapping"), std::string::npos);
  // Every comparison carries its test: same times, so no significant difference.
  const std::string t = adequa::read_text_file(out / "tables" / "table-t.md");
  EXPECT_NE(t.find("n.s."), std::string::npos) << t;
  EXPECT_NE(t.find("The partitioner chose the cpu mapping"), std::string::npos);
}

TEST(OneDefinition, ThePaperMappingFileDrivesTheAccelModeAndThePaperPredictions) {
  using adequa::Graph;
  using adequa::Mapping;
  const fs::path file = adequa::paper_mapping_file("hoofr");
  const Mapping m = Mapping::load(file.string());
  // On the paper's graph: the executable blocks grouped as the paper's.
  const Graph pg = Graph::load((fs::path(ADEQUA_SOURCE_DIR) / "profiles/paper/hoofr.graph.json").string());
  const Mapping on_paper = adequa::to_paper_graph(m, pg, file.string());
  EXPECT_EQ(on_paper.assignment.at("Extraction"), "pool0");
  EXPECT_EQ(on_paper.assignment.at("Mapping"), "gpu0");
  EXPECT_EQ(on_paper.assignment.at("LoopDetection"), "gpu0");
  EXPECT_EQ(on_paper.assignment.at("MapProcessing"), "gpu0");
  EXPECT_EQ(on_paper.assignment.at("Camera"), "cpu0");
  // It is a valid mapping of the paper's platforms.
  for (const char* plat : {"scenarios/paper-laptop-i7-mx110.json", "scenarios/paper-jetson-tx1.json"})
    on_paper.validate(pg, adequa::Platform::load((fs::path(ADEQUA_SOURCE_DIR) / plat).string()), plat);
  const Graph rg = Graph::load((fs::path(ADEQUA_SOURCE_DIR) / "profiles/paper/ratslam.graph.json").string());
  const Mapping r = adequa::to_paper_graph(Mapping::load(adequa::paper_mapping_file("ratslam").string()), rg, "ratslam");
  for (const char* fb : {"FB1", "FB2", "FB3", "FB4", "FB5"}) EXPECT_EQ(r.assignment.at(fb), "gpu0") << fb;
  // The plan's paper partitions name these files (and no other definition exists).
  for (const auto& pp : load_plan(fs::path(ADEQUA_SOURCE_DIR) / "scenarios/reproduce.json", ADEQUA_SOURCE_DIR).paper_partitions)
    EXPECT_TRUE(pp.paper_mapping == "profiles/paper/hoofr-paper.mapping.json" || pp.paper_mapping == "profiles/paper/ratslam-paper.mapping.json")
        << pp.paper_mapping;
}

TEST(OneDefinition, RetargetingByKindFollowsThePlatformAndRefusesWhatItCannotRun) {
  using adequa::Graph;
  using adequa::Mapping;
  Graph g = Graph::from_json(json::parse(R"({"format": "adequa.graph/1", "name": "g", "blocks": [
      {"id": "src", "kinds": ["cpu"], "io": true}, {"id": "work", "kinds": ["cpu", "cpu_pool", "opencl"]}, {"id": "seq", "kinds": ["cpu"]}],
      "edges": [{"from": "src", "to": "work", "bytes": 8}, {"from": "work", "to": "seq", "bytes": 8}]})"),
                             "g.json");
  Mapping m = Mapping::from_json(json::parse(R"({"format": "adequa.mapping/1", "assignment": {"src": "cpu0", "work": "gpu0", "seq": "cpu0", "absent": "cpu0"},
      "unit_kinds": {"cpu0": "cpu", "gpu0": "accelerator"}})"),
                                 "m.json");
  auto on = adequa::retarget_by_kind(m, g, adequa::Platform::local_default(true), "m.json");
  ASSERT_TRUE(on);
  EXPECT_EQ(on->assignment.at("work"), "ocl0");
  EXPECT_EQ(on->assignment.at("src"), "cpu0");
  EXPECT_EQ(on->assignment.count("absent"), 0u);
  EXPECT_FALSE(adequa::retarget_by_kind(m, g, adequa::Platform::local_default(false), "m.json"));  // no accelerator: not available
  m.assignment["seq"] = "gpu0";  // seq has no accelerator implementation
  try {
    adequa::retarget_by_kind(m, g, adequa::Platform::local_default(true), "m.json");
    ADD_FAILURE() << "accepted";
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.json: assignment.seq"), std::string::npos) << e.what();
  }
}

TEST(OneDefinition, OneSolverPolicy) {
  using namespace adequa::partition;
  // A chain of n tasks on 3 identical cores (STG format).
  auto chain = [](int n) {
    std::string t = std::to_string(n) + "\n0 0 0\n";
    for (int i = 1; i <= n; ++i) t += std::to_string(i) + " " + std::to_string(1 + i % 5) + " 1 " + std::to_string(i - 1) + "\n";
    t += std::to_string(n + 1) + " 0 1 " + std::to_string(n) + "\n";
    StgInstance s = parse_stg(t, "chain.stg", 3);
    return build_problem(s.graph, s.profile, s.platform);
  };
  Options sync;
  sync.model = Model::Sync;
  Options async;
  async.model = Model::Async;
  EXPECT_EQ(auto_solver(chain(8), sync), "mincut");  // one memory space: exact and polynomial
  EXPECT_EQ(auto_solver(chain(8), async), "bnb");
  EXPECT_EQ(auto_solver(chain(kAutoBnbBlocks - 2), async), "bnb");  // + entry and exit
  EXPECT_EQ(auto_solver(chain(kAutoBnbBlocks + 10), async), "peft");
  Options dl = sync;
  dl.deadline_ms = 100;  // mincut takes no deadline
  EXPECT_EQ(auto_solver(chain(8), dl), "exhaustive");
  EXPECT_EQ(auto_solver(chain(40), dl), "anneal");
  // The policy lives in auto_solver only: `partition --solver auto`, reproduce and the report call
  // it and pick no solver of their own.
  for (const char* f : {"harness/cli/cmd_partition.cpp", "harness/report/reproduce.cpp", "harness/report/report.cpp"}) {
    const std::string src = adequa::read_text_file(fs::path(ADEQUA_SOURCE_DIR) / f);
    EXPECT_NE(src.find("auto_solver("), std::string::npos) << f;
    EXPECT_EQ(src.find("? \"mincut\""), std::string::npos) << f << " picks a solver itself";
  }
}
