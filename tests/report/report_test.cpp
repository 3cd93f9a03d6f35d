// harness/report: the paper's table arithmetic and layout, the traceability of every cell to
// run records, failed and interrupted runs reported but never averaged, and `adequa reproduce`
// end to end on tiny frame counts.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "harness/model/platform.hpp"
#include "harness/report/cpu_load.hpp"
#include "harness/report/internal.hpp"
#include "harness/report/plan.hpp"
#include "harness/report/records.hpp"
#include "harness/report/reproduce.hpp"
#include "harness/report/tables.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;
using namespace adequa::report;

namespace {

fs::path tmp_root() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("adequa_report_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

struct Result {
  int code;
  std::string out, err;
};

Result run_adequa(const std::string& args, const std::string& prefix = "") {
  fs::path out = tmp_root() / "stdout.txt", err = tmp_root() / "stderr.txt";
  std::string cmd = prefix.empty() ? std::string(ADEQUA_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string()
                                   : "bash -c '" + std::string(ADEQUA_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string() + prefix + "'";
  if (std::getenv("ADEQUA_TEST_VERBOSE")) std::fprintf(stderr, "%s\n", cmd.c_str());
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

Plan source_plan() { return load_plan(fs::path(ADEQUA_SOURCE_DIR) / "scenarios" / "reproduce.json", ADEQUA_SOURCE_DIR); }

const TableSpec& spec(const Plan& p, const std::string& id) {
  for (const auto& t : p.tables)
    if (t.id == id) return t;
  throw std::runtime_error("no " + id);
}

// A results folder as run_session writes it: summary.json and records.csv, with per (run, frame,
// block) the duration ms_of(run, frame, block) in ns, blocks one after another.
struct FakeRun {
  std::vector<std::string> blocks;
  int runs = 2;
  int frames = 4;
  std::set<int> partial;  // runs marked partial (their rows go to records.partial.csv)
  bool leak_partial_rows = false;  // also put a partial run's rows into records.csv (must be ignored)
};

double ms_of(int run, int frame, std::size_t b, double scale) { return scale * (1.0 + double(b) + 0.5 * run + 0.1 * frame); }

void write_fake(const fs::path& dir, const FakeRun& f, double scale, const std::string& mode) {
  fs::create_directories(dir);
  std::string csv = "run,frame,block,unit,start_ns,end_ns,bytes,device_ns\n", partial = csv;
  json runs = json::array();
  std::int64_t t = 0;
  for (int r = 0; r < f.runs; ++r) {
    bool part = f.partial.count(r) > 0;
    int nf = part ? f.frames / 2 : f.frames;
    for (int fr = 0; fr < nf; ++fr)
      for (std::size_t b = 0; b < f.blocks.size(); ++b) {
        std::int64_t d = std::int64_t(std::llround(ms_of(r, fr, b, scale) * 1e6));
        std::string row = std::to_string(r) + "," + std::to_string(fr) + "," + f.blocks[b] + ",cpu0," + std::to_string(t) + "," + std::to_string(t + d) + ",,\n";
        t += d + 1000;
        (part ? partial : csv) += row;
        if (part && f.leak_partial_rows) csv += row;
      }
    runs.push_back({{"run", r}, {"status", part ? "partial" : "complete"}, {"frames_done", nf}, {"frames_planned", f.frames}});
  }
  json s = {{"format", "adequa.run/1"}, {"name", "fake"}, {"mode", mode}, {"model", "sync"}, {"runs_requested", f.runs}, {"frames", f.frames},
            {"warmup", 0}, {"runs", runs}, {"units", {{"cpu0", {{"kind", "cpu"}, {"memory", "host"}}}}}};
  adequa::write_file_atomic(dir / "summary.json", adequa::dump_pretty(s));
  adequa::write_file_atomic(dir / "records.csv", csv);
  if (!f.partial.empty()) adequa::write_file_atomic(dir / "records.partial.csv", partial);
}

// The expected cell by the paper's protocol: per run the mean per frame of the summed blocks,
// then the mean over complete runs.
double expected_cell(const FakeRun& f, const std::vector<std::size_t>& blocks, double scale) {
  double sum = 0;
  int n = 0;
  for (int r = 0; r < f.runs; ++r) {
    if (f.partial.count(r)) continue;
    double run = 0;
    for (int fr = 0; fr < f.frames; ++fr)
      for (std::size_t b : blocks) run += ms_of(r, fr, b, scale);
    sum += run / f.frames;
    ++n;
  }
  return sum / n;
}

}  // namespace

TEST(ReportArithmetic, AccelerationPercentIsOneMinusRatio) {
  EXPECT_NEAR(acceleration_pct(31.93, 183.17), 82.57, 0.005);  // Table IV FB1
  EXPECT_NEAR(acceleration_pct(0.09, 0.13), 30.77, 0.005);     // Table V FB5: the paper prints 30.73
  EXPECT_NEAR(acceleration_pct(27.88, 52.76), 47.16, 0.005);   // Table VI Mapping, against multi-core
  EXPECT_DOUBLE_EQ(acceleration_pct(2.0, 2.0), 0.0);
  EXPECT_LT(acceleration_pct(3.0, 2.0), 0.0);                  // slower is a negative acceleration
  EXPECT_TRUE(std::isnan(acceleration_pct(1.0, 0.0)));
  auto [m, s] = mean_std({1.0, 2.0, 3.0, 6.0});
  EXPECT_DOUBLE_EQ(m, 3.0);
  EXPECT_NEAR(s, std::sqrt(14.0 / 3.0), 1e-12);
}

TEST(ReportRecords, CellIsTheMeanOfRunMeansFromCompleteRunsOnly) {
  FakeRun f;
  f.blocks = {"A", "B"};
  f.runs = 3;
  f.partial = {2};
  f.leak_partial_rows = true;  // even if a partial run's rows were in records.csv, they are not counted
  fs::path dir = tmp_root() / "cells" / "cpu";
  write_fake(dir, f, 1.0, "cpu");
  RunFolder rf = read_run_folder(dir, "cpu", tmp_root() / "cells");
  EXPECT_EQ(rf.status, "interrupted");
  EXPECT_NE(rf.reason.find("1 partial"), std::string::npos) << rf.reason;
  EXPECT_EQ(rf.complete_runs, (std::vector<int>{0, 1}));
  Cell c = block_time_cell(rf, {"A", "B"});
  ASSERT_TRUE(c.available);
  EXPECT_EQ(c.n_runs, 2);
  EXPECT_EQ(c.frames, 8);
  EXPECT_NEAR(c.mean, expected_cell(f, {0, 1}, 1.0), 1e-6);
  // Run means differ by 2 x 0.5 ms between runs 0 and 1: std of {m, m + 1} = 1/sqrt(2).
  EXPECT_NEAR(c.std, 1.0 / std::sqrt(2.0), 1e-6);
  EXPECT_EQ(c.source["records"], "cpu/records.csv");
  EXPECT_EQ(c.source["runs"], json({0, 1}));
  Cell inv = block_invocation_cell(rf, "B");
  EXPECT_NEAR(inv.mean, expected_cell(f, {1}, 1.0), 1e-6);  // one invocation per frame here
}

TEST(ReportRecords, MalformedRecordsNameTheLine) {
  try {
    parse_records("run,frame,block,unit,start_ns,end_ns\n0,1,A,cpu0,5,x\n", "r.csv");
    FAIL();
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_records("frame,run\n", "r.csv"), adequa::InputError);
}

TEST(ReportTables, TableSixInThePapersLayoutWithRecomputedPercentages) {
  Plan plan = source_plan();
  const TableSpec& t6 = spec(plan, "Table VI");
  FakeRun f;
  f.blocks = {"source", "extract_left", "extract_right", "mapping", "loop_detection", "map_processing", "sink"};
  fs::path root = tmp_root() / "t6";
  write_fake(root / "cpu", f, 1.0, "cpu");
  write_fake(root / "multicore", f, 0.5, "multicore");
  std::map<std::string, RunFolder> folders;
  folders.emplace("cpu", read_run_folder(root / "cpu", "cpu", root));
  folders.emplace("multicore", read_run_folder(root / "multicore", "multicore", root));
  folders.emplace("accel", RunFolder{});
  folders["accel"].status = "not available";
  folders["accel"].reason = "no accelerator mapping";
  adequa::Profile paper = adequa::Profile::load(plan.resolve(t6.paper_profile).string());
  BuiltTable bt = build_table(t6, folders, &paper);
  // Rows: the paper's four blocks, then the total; columns: CPU, multi-core, CPU-accelerator, partitioner.
  ASSERT_EQ(bt.rows.size(), 5u);
  EXPECT_EQ(bt.rows[0].spec.label, "Extraction");
  EXPECT_EQ(bt.rows[1].spec.label, "Mapping");
  EXPECT_EQ(bt.rows[2].spec.label, "Loop detection");
  EXPECT_EQ(bt.rows[3].spec.label, "Map processing");
  EXPECT_TRUE(bt.rows[4].is_total);
  ASSERT_EQ(bt.spec.columns.size(), 4u);
  EXPECT_EQ(bt.spec.columns[0].label, "CPU");
  EXPECT_EQ(bt.spec.columns[1].label, "multi-core CPU");
  // Extraction is the sum of the left and right extractors.
  EXPECT_NEAR(bt.rows[0].ours[0].mean, expected_cell(f, {1, 2}, 1.0), 1e-6);
  EXPECT_NEAR(bt.rows[0].ours[1].mean, expected_cell(f, {1, 2}, 0.5), 1e-6);
  // Our acceleration: multi-core vs CPU from the cells' means; CPU-accelerator not available with its reason.
  ASSERT_TRUE(bt.rows[1].ours_acc[0].available);
  EXPECT_NEAR(bt.rows[1].ours_acc[0].pct, 50.0, 1e-6);
  EXPECT_FALSE(bt.rows[1].ours_acc[1].available);
  EXPECT_NE(bt.column_status[2].find("not available: no accelerator mapping"), std::string::npos);
  // The paper's values beside ours, its percentages recomputed, its printed ones kept and flagged.
  EXPECT_DOUBLE_EQ(*bt.rows[1].paper[0], 52.79);
  EXPECT_DOUBLE_EQ(*bt.rows[1].paper[2], 27.88);
  EXPECT_NEAR(*bt.rows[1].paper_acc[1], (1 - 27.88 / 52.76) * 100, 1e-9);
  EXPECT_NEAR(*bt.rows[3].paper_acc[1], 57.78, 0.005);
  EXPECT_DOUBLE_EQ(*bt.rows[3].printed_acc[1], 58.85);
  EXPECT_TRUE(bt.rows[3].disagrees[1]);
  EXPECT_FALSE(bt.rows[1].disagrees[1]);
  EXPECT_NEAR(*bt.rows[4].paper[0], 8.6 + 52.79 + 15.38 + 0.48, 1e-9);
  std::string md = table_markdown(bt);
  EXPECT_NE(md.find("| group | block | CPU (ours, ms) | CPU (paper, ms) | multi-core CPU (ours, ms)"), std::string::npos) << md;
  EXPECT_NE(md.find("printed 58.85 ⚠"), std::string::npos);
  EXPECT_NE(md.find("(n=2)"), std::string::npos);
  std::string tex = table_latex(bt);
  EXPECT_NE(tex.find("\\begin{tabular}"), std::string::npos);
  EXPECT_NE(tex.find("Loop detection"), std::string::npos);
  std::string csv = table_csv(bt);
  EXPECT_NE(csv.find("\"multicore/records.csv\""), std::string::npos);
}

TEST(ReportTables, TableFourInThePapersLayout) {
  Plan plan = source_plan();
  const TableSpec& t4 = spec(plan, "Table IV");
  FakeRun f;
  f.blocks = {"FB1", "FB2", "FB3", "FB4", "FB5"};
  fs::path root = tmp_root() / "t4";
  write_fake(root / "multicore", f, 1.0, "multicore");
  write_fake(root / "accel", f, 0.25, "accel");
  std::map<std::string, RunFolder> folders;
  for (const char* m : {"multicore", "accel"}) folders.emplace(m, read_run_folder(root / m, m, root));
  folders.emplace("cpu", RunFolder{});
  folders["cpu"].status = "failed";
  folders["cpu"].reason = "it broke";
  adequa::Profile paper = adequa::Profile::load(plan.resolve(t4.paper_profile).string());
  BuiltTable bt = build_table(t4, folders, &paper);
  // The paper's rows FB1..FB5 with their groups, then the total; its columns multi-core CPU and
  // CPU-GPU first, then the acceleration %.
  ASSERT_EQ(bt.rows.size(), 6u);
  const char* groups[] = {"Local view", "Pose cells", "Pose cells", "Experience map", "Experience map"};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(bt.rows[i].spec.label, "FB" + std::to_string(i + 1));
    EXPECT_EQ(bt.rows[i].spec.group, groups[i]);
    EXPECT_NEAR(bt.rows[i].ours[0].mean, expected_cell(f, {i}, 1.0), 1e-6);
    EXPECT_NEAR(bt.rows[i].ours[1].mean, expected_cell(f, {i}, 0.25), 1e-6);
    ASSERT_TRUE(bt.rows[i].ours_acc[0].available);
    EXPECT_NEAR(bt.rows[i].ours_acc[0].pct, 75.0, 1e-6);  // (1 − 0.25) × 100
  }
  EXPECT_TRUE(bt.rows[5].is_total);
  EXPECT_NEAR(bt.rows[5].ours[0].mean, expected_cell(f, {0, 1, 2, 3, 4}, 1.0), 1e-6);
  EXPECT_DOUBLE_EQ(*bt.rows[0].paper[0], 183.17);
  EXPECT_DOUBLE_EQ(*bt.rows[0].paper[1], 31.93);
  EXPECT_NEAR(*bt.rows[0].paper_acc[0], 82.57, 0.005);
  EXPECT_EQ(bt.spec.columns[0].label, "multi-core CPU");
  EXPECT_EQ(bt.spec.columns[1].label, "CPU-accelerator");
  // The failed single-core column is said, with its reason, not filled.
  EXPECT_FALSE(bt.rows[0].ours[2].available);
  EXPECT_NE(bt.column_status[2].find("it broke"), std::string::npos) << bt.column_status[2];
  std::string md = table_markdown(bt);
  EXPECT_NE(md.find("| group | block | multi-core CPU (ours, ms) | multi-core CPU (paper, ms) | CPU-accelerator (ours, ms) | CPU-accelerator (paper, ms)"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| Local view | FB1 |"), std::string::npos) << md;
}

TEST(ReportTables, PaperTablesFlagTheirOwnInconsistencies) {
  Plan plan = source_plan();
  const TableSpec& t7 = spec(plan, "Table VII");
  BuiltTable bt = build_paper_table(t7, adequa::Profile::load(plan.resolve(t7.paper_profile).string()));
  bool dup = false;
  for (const auto& n : bt.notes) dup |= n.find("\"Mapping\" and \"Loop detection\" are identical") != std::string::npos;
  EXPECT_TRUE(dup);
  const TableSpec& t5 = spec(plan, "Table V");
  BuiltTable b5 = build_paper_table(t5, adequa::Profile::load(plan.resolve(t5.paper_profile).string()));
  EXPECT_TRUE(b5.rows[4].disagrees[0]);  // FB5: 30.77 recomputed, 30.73 printed
  EXPECT_NEAR(*b5.rows[4].paper_acc[0], 30.77, 0.005);
  const TableSpec& t4 = spec(plan, "Table IV");
  BuiltTable b4 = build_paper_table(t4, adequa::Profile::load(plan.resolve(t4.paper_profile).string()));
  for (std::size_t i = 0; i < 5; ++i) EXPECT_FALSE(b4.rows[i].disagrees[0]) << i;  // Table IV is consistent
  EXPECT_NEAR(*b4.rows[5].paper[0], 356.5, 1e-9);  // the totals paper-tables.md derives
  EXPECT_NEAR(*b4.rows[5].paper[1], 139.36, 1e-9);
}

TEST(ReportPlan, BadPlansNameTheKey) {
  auto bad = [](const std::string& text, const std::string& key) {
    try {
      plan_from_json(json::parse(text), "plan.json", ADEQUA_SOURCE_DIR);
      ADD_FAILURE() << "accepted " << text;
    } catch (const adequa::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  bad(R"({"format": "adequa.graph/1", "studies": []})", "format");
  bad(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "a", "algorithm": "x", "modes": ["gpu"]}]})", "modes[0]");
  bad(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "a", "algorithm": "x"}],
          "tables": [{"id": "T", "study": "b", "columns": [], "rows": []}]})", "no study \"b\"");
  bad(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "a", "algorithm": "x"}],
          "tables": [{"id": "T", "study": "a", "columns": [{"mode": "cpu"}], "accelerations": [{"of": "accel", "vs": "cpu"}], "rows": []}]})",
      "accelerations[0].of");
  bad(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "a", "algorithm": "x", "validate": {"runs": 0}}]})", "validate.runs");
  bad(R"({"format": "adequa.reproduce-plan/1", "studies": [{"id": "a", "algorithm": "x", "validate": {"mappings": 3}}]})", "mappings");
  // The source plan asks for the validation of both studies.
  Plan p = load_plan(fs::path(ADEQUA_SOURCE_DIR) / "scenarios" / "reproduce.json", ADEQUA_SOURCE_DIR);
  for (const auto& st : p.studies) EXPECT_TRUE(st.validate.has_value()) << st.id;
}

TEST(ReportCommand, PaperTablesAndDecisions) {
  fs::path out = tmp_root() / "paper";
  Result r = run_adequa("reproduce --paper --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  std::string md = adequa::read_text_file(out / "report.md");
  for (const char* h : {"## Table IV", "## Table V", "## Table VI", "## Table VII", "partitioner's decisions"})
    EXPECT_NE(md.find(h), std::string::npos) << h;
  EXPECT_NE(md.find("printed 58.85 ⚠"), std::string::npos);
  EXPECT_NE(md.find("printed 30.73 ⚠"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "tables" / "table-iv.tex"));
  json s = adequa::load_json_file(out / "reproduce-paper.json");
  EXPECT_EQ(s["partitions"].size(), 8u);  // 4 cases x 2 models
  for (const auto& p : s["partitions"]) EXPECT_TRUE(fs::exists(out / p["mapping"].get<std::string>()));
}

// A plan that runs RatSLAM only, with tiny frame counts (and a failing study).
fs::path tiny_plan(bool profile) {
  json plan = json::parse(adequa::read_text_file(fs::path(ADEQUA_SOURCE_DIR) / "scenarios" / "reproduce.json"));
  json& rs = plan["studies"][0];
  rs["profile"] = {{"frames", 3}, {"quick_frames", 3}, {"warmup", 1}, {"enabled", profile}};
  // The out-of-sample validation step: in the reproduction that writes every part, tiny; the
  // other tests leave it out (it is tested on its own in tests/validate).
  if (profile) rs["validate"] = {{"runs", 1}, {"quick_runs", 1}, {"max_mappings", 3}, {"quick_max_mappings", 3}};
  else rs.erase("validate");
  json broken = {{"id", "hoofr"}, {"algorithm", "hoofr"}, {"title", "HOOFR-SLAM without a dataset (must fail, reported)"}, {"modes", {"cpu", "multicore"}},
                 {"profile", {{"enabled", false}}}};
  plan["studies"][1] = broken;
  fs::path p = tmp_root() / (profile ? "plan-profile.json" : "plan.json");
  adequa::write_file_atomic(p, adequa::dump_pretty(plan));
  return p;
}

// This machine's CPU as two units, without OpenCL, so that the tests need no calibration and
// the CPU+accelerator mapping is "not available" with its reason.
std::string cpu_platform() {
  fs::path p = tmp_root() / "cpu.platform.json";
  adequa::write_file_atomic(p, R"({"format": "adequa.platform/1", "name": "test-cpu", "units": [
    {"id": "cpu0", "kind": "cpu", "memory": "host", "threads": 1},
    {"id": "pool0", "kind": "cpu_pool", "memory": "host", "threads": 2}], "links": []})");
  return p.string();
}

void check_traceable(const fs::path& out) {
  // Every measured cell of every table names its records and runs; recomputing it from that
  // file gives the cell's value.
  int checked = 0;
  std::map<std::string, RunFolder> folders;  // a full-protocol records.csv is 20 MB: read each once
  for (const auto& e : fs::directory_iterator(out / "tables")) {
    if (e.path().extension() != ".json") continue;
    json t = adequa::load_json_file(e.path());
    if (t.value("format", "") != "adequa.report-table/1") continue;
    for (const auto& row : t["rows"])
      for (const auto& c : row["cells"]) {
        if (!c.value("available", false)) continue;
        fs::path rec = out / c["source"]["records"].get<std::string>();
        ASSERT_TRUE(fs::exists(rec)) << rec;
        fs::path dir = rec.parent_path();
        auto it = folders.find(dir.string());
        if (it == folders.end()) it = folders.emplace(dir.string(), read_run_folder(dir, c["column"], out)).first;
        const RunFolder& rf = it->second;
        std::vector<std::string> blocks = c["source"]["blocks"].get<std::vector<std::string>>();
        Cell again = block_time_cell(rf, blocks);
        EXPECT_NEAR(again.mean, c["mean_ms"].get<double>(), 1e-9);
        EXPECT_EQ(json(rf.complete_runs), c["source"]["runs"]);
        ++checked;
      }
  }
  EXPECT_GT(checked, 0);
}

// Every number of the figures and of predicted-versus-measured names the records it came from,
// and recomputing it from them gives the same value.
void check_figures_traceable(const fs::path& out) {
  int checked = 0;
  std::map<std::string, RunFolder> folders;
  auto folder = [&](const fs::path& dir, const std::string& mode) -> const RunFolder& {
    auto it = folders.find(dir.string());
    if (it == folders.end()) it = folders.emplace(dir.string(), read_run_folder(dir, mode, out)).first;
    return it->second;
  };
  json fig = adequa::load_json_file(out / "figures" / "fig7-ratslam.json");
  auto again = [&](const json& src) {
    fs::path rec = out / src["records"].get<std::string>();
    const RunFolder& rf = folder(rec.parent_path(), rec.parent_path().filename().string());
    EXPECT_EQ(json(rf.complete_runs), src["runs"]);
    return block_time_cell(rf, src["blocks"].get<std::vector<std::string>>()).mean;
  };
  for (const auto& s : fig["series"]) {
    if (!s.contains("sources")) continue;
    for (std::size_t i = 0; i < s["sources"].size(); ++i) {
      const json& src = s["sources"][i];
      if (src.is_null()) continue;
      double of = again(src["of"]), vs = again(src["vs"]);
      EXPECT_NEAR(of, src["of_ms"].get<double>(), 1e-9);
      EXPECT_NEAR(vs, src["vs_ms"].get<double>(), 1e-9);
      EXPECT_NEAR(s["values"][i].get<double>(), acceleration_pct(of, vs), 1e-9);
      ++checked;
    }
  }
  // Growth: each block's line is its per-frame time in the named run of the named records.
  {
    json gj = adequa::load_json_file(out / "figures" / "growth-ratslam.json");
    fs::path rec = out / gj["source"]["records"].get<std::string>();
    const RunFolder& rf = folder(rec.parent_path(), rec.parent_path().filename().string());
    int run = gj["source"]["run"].get<int>();
    for (const auto& s : gj["series"]) {
      std::map<std::int64_t, double> per_frame;
      for (const auto& r : rf.rows)
        if (r.run == run && r.block == s["label"].get<std::string>()) per_frame[r.frame] += r.ms();
      ASSERT_EQ(per_frame.size(), s["y"].size()) << s["label"];
      std::size_t i = 0;
      for (const auto& [fr, v] : per_frame) EXPECT_NEAR(v, s["y"][i++].get<double>(), 1e-9);
      ++checked;
    }
  }
  // Predicted versus measured: the measured column from its records and runs.
  std::string csv = adequa::read_text_file(out / "tables" / "predicted-vs-measured-ratslam.csv");
  std::size_t p = csv.find('\n') + 1;
  while (p < csv.size()) {
    std::size_t e = csv.find('\n', p);
    std::string line = csv.substr(p, e - p);
    p = e + 1;
    std::vector<std::string> f;
    for (std::size_t a = 0, c; (c = line.find(',', a)), true; a = c + 1) {
      f.push_back(line.substr(a, c == std::string::npos ? std::string::npos : c - a));
      if (c == std::string::npos) break;
    }
    ASSERT_EQ(f.size(), 10u) << line;
    if (f[4].empty()) continue;
    fs::path rec = out / f[8];
    const RunFolder& rf = folder(rec.parent_path(), f[0]);
    std::string runs_txt = f[9].substr(1, f[9].size() - 2);
    std::vector<int> runs;
    for (std::size_t a = 0; a < runs_txt.size();) {
      std::size_t c = runs_txt.find(' ', a);
      runs.push_back(std::stoi(runs_txt.substr(a, c - a)));
      a = c == std::string::npos ? runs_txt.size() : c + 1;
    }
    RunFolder sub = subset(rf, runs);
    Cell c = f[1] == "frame" ? frame_time_cell(sub) : block_invocation_cell(sub, f[1]);
    ASSERT_TRUE(c.available) << line;
    EXPECT_NEAR(c.mean, std::stod(f[4]), 1e-5) << line;
    ++checked;
  }
  // CPU load per core: each plotted line is the rows of its run in the named cpu_load.csv.
  for (const auto& e : fs::directory_iterator(out / "figures")) {
    std::string name = e.path().filename().string();
    if (name.rfind("cpu-load-", 0) != 0 || e.path().extension() != ".json") continue;
    // Named: a range-for over load_json_file(...)["panels"] iterates a destroyed temporary (ASan:
    // heap-use-after-free).
    const adequa::json fig = adequa::load_json_file(e.path());
    for (const auto& lj : fig["panels"]) {
      auto rows = parse_cpu_load_csv(adequa::read_text_file(out / lj["records"].get<std::string>()), lj["records"].get<std::string>());
      for (const auto& s : lj["series"]) {
        std::vector<double> y;
        for (const auto& r : rows)
          if (r.run == lj["run"].get<int>() && r.cpu == s["label"].get<std::string>()) y.push_back(r.busy_pct);
        EXPECT_EQ(json(y), s["y"]) << name;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 0);
}

// The reference results checked into the repository trace to the records checked in beside
// them: every table cell and figure bar recomputes from its records.csv. The full-protocol
// folder keeps its records xz-compressed; they are unpacked into a copy.
TEST(ReportReference, CheckedInResultsTraceToTheirRecords) {
  const fs::path quick = fs::path(ADEQUA_SOURCE_DIR) / "results" / "reference";
  ASSERT_TRUE(fs::exists(quick / "report.md"));
  check_traceable(quick);
  check_figures_traceable(quick);
  const fs::path full = fs::path(ADEQUA_SOURCE_DIR) / "results" / "reference-full";
  ASSERT_TRUE(fs::exists(full / "report.md"));
  if (std::system("xz --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "needs xz to unpack results/reference-full's records";
  const fs::path copy = tmp_root() / "reference-full";
  fs::remove_all(copy);
  fs::copy(full, copy, fs::copy_options::recursive);
  int unpacked = 0;
  for (const auto& e : fs::recursive_directory_iterator(copy))
    if (e.path().filename() == "records.csv.xz") {
      ASSERT_EQ(std::system(("xz -d '" + e.path().string() + "'").c_str()), 0) << e.path();
      ++unpacked;
    }
  EXPECT_EQ(unpacked, 10);  // 4 mappings x 2 algorithms, and the 2 runs under callgrind
  check_traceable(copy);
  check_figures_traceable(copy);
  fs::remove_all(copy);
}

TEST(ReportCommand, QuickReproductionOfRatSlamWritesEveryPart) {
  fs::path out = tmp_root() / "quick";
  Result r = run_adequa("reproduce --quick --runs 2 --frames 6 --warmup 1 --quiet --scenario " + cpu_platform() + " --plan " + tiny_plan(true).string() +
                        " --out " + out.string());
  // The plan's second study cannot run (no dataset): the report is written, and the command
  // fails naming the step (a reproduction with a failed step is not a result; issues 17, 23).
  ASSERT_EQ(r.code, 1) << r.err << r.out;
  EXPECT_NE(r.err.find("FAILED hoofr/cpu"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("report: "), std::string::npos);
  std::string md = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md.find("> - FAILED: hoofr/cpu"), std::string::npos);
  // RatSLAM's accuracy beside its timings, checked by the plan's gate.
  EXPECT_NE(md.find("map error m "), std::string::npos);
  for (const char* h : {"## Table I", "## Table IV", "## Table V", "## Predicted (partitioner) versus measured", "## Fig. 7", "## Growth",
                        "## CPU load", "## Power", "# Discussion"})
    EXPECT_NE(md.find(h), std::string::npos) << h;
  // The discussion weighs each study against the paper's 33 ms budget, from the tables' times.
  EXPECT_NE(md.find("Against the paper's 33 ms real-time budget: "), std::string::npos) << md;
  // The CPU+accelerator column says why it is empty until the algorithm has an accelerator mapping.
  json rep = adequa::load_json_file(out / "reproduce.json");
  const json& accel = rep["studies"]["ratslam"]["mappings"]["accel"];
  EXPECT_EQ(accel["status"], "not available");
  EXPECT_NE(accel["reason"].get<std::string>().find("no accelerator unit"), std::string::npos);
  EXPECT_NE(md.find("CPU-accelerator (ours): not available"), std::string::npos);
  EXPECT_EQ(rep["studies"]["ratslam"]["mappings"]["cpu"]["status"], "complete");
  EXPECT_EQ(rep["studies"]["ratslam"]["mappings"]["partitioned"]["status"], "complete");
  EXPECT_TRUE(fs::exists(out / "ratslam" / "partitioned.mapping.json"));
  // Table I from callgrind when valgrind is here, otherwise the reason.
  if (std::system("valgrind --version >/dev/null 2>&1") == 0) {
    EXPECT_TRUE(fs::exists(out / "ratslam" / "profile" / "profile.json")) << md;
    EXPECT_NE(md.find("beside the paper's Table I"), std::string::npos);
  }
  // The failing study is reported with its reason, never averaged.
  const json& hf = rep["studies"]["hoofr"]["mappings"]["cpu"];
  EXPECT_EQ(hf["status"], "failed");
  EXPECT_NE(hf["reason"].get<std::string>().find("dataset"), std::string::npos);
  EXPECT_NE(md.find("| cpu | failed |"), std::string::npos);
  check_traceable(out);
  check_figures_traceable(out);
  // The out-of-sample validation ran as the study's last step; the report quotes its figures
  // from validate.json, each against the issue's target (issue 17, item 2).
  ASSERT_TRUE(fs::exists(out / "ratslam" / "validate" / "validate.json")) << md;
  json v = adequa::load_json_file(out / "ratslam" / "validate" / "validate.json");
  EXPECT_NE(md.find("## Out-of-sample validation of the partitioner"), std::string::npos);
  EXPECT_NE(md.find(fmt::format("| mappings | {} | {} |", v["metrics"]["out_of_sample"]["n"].get<int>(), v["metrics"]["all"]["n"].get<int>())),
            std::string::npos) << md;
  EXPECT_NE(md.find("| MAPE | "), std::string::npos);
  EXPECT_EQ(rep["studies"]["ratslam"]["validate"]["metrics"], v["metrics"]);
  // The context that decides whether two results compare (issue 17, item 5).
  for (const char* k : {"governor", "load_average", "load_average_end", "compiler", "commit", "cpu"})
    EXPECT_TRUE(rep["context"]["machine"].contains(k)) << k;
  EXPECT_NE(md.find("frequency governor: "), std::string::npos);
  EXPECT_NE(md.find("- load average (1 / 5 / 15 min) at the start: "), std::string::npos);
  json cpu_summary = adequa::load_json_file(out / "ratslam" / "cpu" / "summary.json");
  for (const char* k : {"governor", "load_average", "load_average_end", "compiler", "commit"})
    EXPECT_TRUE(cpu_summary["machine"].contains(k)) << k;
  // CPU load per core: a file per mapping beside its records, one figure per mapping or the reason.
  for (const char* m : {"cpu", "multicore", "partitioned"}) {
    fs::path dir = out / "ratslam" / m;
    json meta = adequa::load_json_file(dir / "cpu_load.json");
    EXPECT_EQ(meta["format"], "adequa.cpu-load/1");
    if (meta["available"].get<bool>()) {
      EXPECT_EQ(adequa::read_text_file(dir / "cpu_load.csv").rfind(kCpuLoadHeader, 0), 0u);
      parse_cpu_load_csv(adequa::read_text_file(dir / "cpu_load.csv"), "cpu_load.csv");  // well formed
    }
    bool drawn = md.find("- **" + std::string(m) + "**: panel from `ratslam/" + m + "/cpu_load.csv`") != std::string::npos;
    bool said = md.find("- **" + std::string(m) + "**: per-core load not recorded: ") != std::string::npos;
    EXPECT_TRUE(drawn != said) << m << "\n" << md;
  }
  if (std::system("python3 -c 'import matplotlib' 2>/dev/null") == 0) {
    EXPECT_TRUE(fs::exists(out / "figures" / "fig7-ratslam.png"));
    EXPECT_TRUE(fs::exists(out / "figures" / "growth-ratslam.png"));
  }
  // A run later marked partial is reported and dropped from every table.
  fs::path cpu = out / "ratslam" / "cpu";
  json s = adequa::load_json_file(cpu / "summary.json");
  s["runs"][1]["status"] = "partial";
  adequa::write_file_atomic(cpu / "summary.json", adequa::dump_pretty(s));
  adequa::write_file_atomic(out / "ratslam" / "multicore" / "cpu_load.json",
                            R"({"format": "adequa.cpu-load/1", "available": false, "reason": "/proc/stat is not readable here"})");
  Plan plan = load_plan(tiny_plan(true), ADEQUA_SOURCE_DIR);
  ReproduceResult again = write_report(plan, adequa::Platform::load((out / "platform.json").string()), out, json::object());
  EXPECT_EQ(again.summary["studies"]["ratslam"]["mappings"]["cpu"]["status"], "interrupted");
  std::string md2 = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md2.find("run 1 partial"), std::string::npos);
  json t4 = adequa::load_json_file(out / "tables" / "table-iv.json");
  for (const auto& row : t4["rows"])
    for (const auto& c : row["cells"])
      if (c["column"] == "cpu" && c.value("available", false)) {
        EXPECT_EQ(c["n_runs"], 1);
        EXPECT_EQ(c["source"]["runs"], json::array({0}));  // json({0}) is 0 under clang, [0] under gcc
      }
  // Where /proc/stat could not be read, the report says so instead of drawing an empty plot.
  std::string md3 = md2;
  EXPECT_NE(md3.find("- **multicore**: per-core load not recorded: /proc/stat could not be read while the runs ran (/proc/stat is not readable here); no panel"),
            std::string::npos)
      << md3;
  json panels = adequa::load_json_file(out / "figures" / "cpu-load-ratslam.json")["panels"];
  for (const auto& pn : panels) EXPECT_NE(pn["mode"], "multicore");
  // The log of this one invocation stays in the report.
  EXPECT_NE(md3.find("Total wall time of the 1 invocation(s)"), std::string::npos);
}

// A timing without its accuracy is not a result (issue 17). A corrupted dataset makes RatSLAM
// diverge for real: every image replaced by the first one, so the view matches template 0 on
// every frame and false loop closures pull the experience map away from the ground truth
// (measured: map error 12.8 m against 0.25 m of dead reckoning on this 120-frame world, where
// the intact dataset gives 0.25 m against 0.25 m). The reproduction marks the mapping INVALID,
// keeps it out of the tables and exits 1 naming it.
TEST(ReportCommand, ADivergingRunIsInvalidAndTheReproductionFails) {
  const fs::path data = tmp_root() / "pano-corrupt", out = tmp_root() / "invalid";
  fs::remove_all(data);
  fs::remove_all(out);
  Result g = run_adequa("dataset synth --kind panoramic --frames 120 --laps 1 --seed 4 --out " + data.string());
  ASSERT_EQ(g.code, 0) << g.err;
  for (const auto& e : fs::directory_iterator(data / "images"))
    if (e.path().filename() != "000000.png") fs::copy_file(data / "images" / "000000.png", e.path(), fs::copy_options::overwrite_existing);
  Result r = run_adequa("reproduce --runs 1 --frames 110 --warmup 0 --quiet --no-profile --only ratslam --scenario " + cpu_platform() + " --plan " +
                        tiny_plan(false).string() + " --dataset ratslam=" + data.string() + " --out " + out.string());
  ASSERT_EQ(r.code, 1) << r.err << r.out;
  EXPECT_NE(r.err.find("INVALID ratslam/cpu: accuracy gate broken: map error m = "), std::string::npos) << r.err;
  const std::string md = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md.find("> - INVALID (accuracy): ratslam/cpu"), std::string::npos) << md;
  EXPECT_NE(md.find("| cpu | **INVALID** |"), std::string::npos);
  json t4 = adequa::load_json_file(out / "tables" / "table-iv.json");
  int cells = 0;
  for (const auto& row : t4["rows"])
    for (const auto& c : row["cells"]) {
      EXPECT_FALSE(c.value("available", false)) << c.dump();  // every mapping ran the same corrupted data
      ++cells;
    }
  EXPECT_GT(cells, 0);
  json rep = adequa::load_json_file(out / "reproduce.json");
  EXPECT_FALSE(rep["invalid"].empty());
  const json& acc = rep["studies"]["ratslam"]["mappings"]["cpu"]["accuracy"];
  EXPECT_GT(acc["metrics"]["map error m"].get<double>(), 5.0);
  EXPECT_LT(acc["metrics"]["odometry error m"].get<double>(), 1.0);
}

TEST(ReportCommand, InterruptKeepsCompleteRunsAndResumeFinishes) {
  fs::path out = tmp_root() / "interrupt";
  std::string args = "reproduce --runs 4 --frames 6 --warmup 0 --quiet --no-profile --only ratslam --scenario " + cpu_platform() + " --plan " +
                     tiny_plan(false).string() + " --out " + out.string();
  fs::path rec = out / "ratslam" / "cpu" / "records.csv";
  // SIGINT once the first run of the first mapping is complete, as a user's Ctrl-C would, and
  // again every 0.2 s until it stops: run_plot (harness/util/plot.cpp) runs python through
  // std::system(), which ignores SIGINT in the caller while the plot draws, so a single signal
  // that lands inside RatSLAM's per-run map plot is lost.
  Result r = run_adequa(args, " & pid=$!; for i in $(seq 1 1200); do [ -f " + rec.string() +
                                  " ] && break; sleep 0.05; done; while kill -INT $pid 2>/dev/null; do sleep 0.2; done; wait $pid");
  ASSERT_EQ(r.code, 130) << r.err;
  // Nothing truncated: every JSON parses; completed runs are marked complete, at most one partial,
  // and the mapping that was running is reported as interrupted, not complete.
  json rep = adequa::load_json_file(out / "reproduce.json");
  int interrupted = 0, unfinished = 0;
  for (const char* m : {"cpu", "multicore", "partitioned"}) {
    if (!fs::exists(out / "ratslam" / m / "summary.json")) {
      ++unfinished;  // the signal came before this mapping started
      continue;
    }
    json s = adequa::load_json_file(out / "ratslam" / m / "summary.json");
    int complete = 0, partial = 0;
    for (const auto& x : s["runs"]) (x["status"] == "complete" ? complete : partial) += 1;
    EXPECT_LE(partial, 1) << m;
    if (complete < 4) {
      ++interrupted;
      EXPECT_EQ(rep["studies"]["ratslam"]["mappings"][m]["status"], "interrupted") << m;
    }
  }
  EXPECT_LE(interrupted, 1);  // 0 when the signal fell between two mappings
  EXPECT_GE(interrupted + unfinished, 1);
  std::string md = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md.find("**interrupted**"), std::string::npos);
  // (Without --quiet: off a terminal the progress line stays silent.)
  std::string resume_args = args + " --resume";
  resume_args.replace(resume_args.find(" --quiet"), 8, "");
  Result again = run_adequa(resume_args);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(again.err.find(" run 2/4"), std::string::npos) << again.err;
  EXPECT_EQ(again.err.find('\r'), std::string::npos);
  json s2 = adequa::load_json_file(out / "ratslam" / "cpu" / "summary.json");
  EXPECT_EQ(s2["runs_complete"], 4);
  rep = adequa::load_json_file(out / "reproduce.json");
  EXPECT_EQ(rep["studies"]["ratslam"]["mappings"]["cpu"]["status"], "complete");
  EXPECT_EQ(rep["studies"]["ratslam"]["mappings"]["multicore"]["status"], "complete");
  EXPECT_EQ(rep["studies"]["ratslam"]["mappings"]["partitioned"]["status"], "complete");
  // Both invocations are in the log: the interrupted one and the resume, which kept the runs the
  // first completed and ran the rest.
  json log = adequa::load_json_file(out / "reproduce_log.json");
  ASSERT_EQ(log["invocations"].size(), 2u);
  EXPECT_EQ(log["invocations"][0]["status"], "interrupted");
  EXPECT_EQ(log["invocations"][1]["status"], "complete");
  EXPECT_FALSE(log["invocations"][0]["command"].get<std::string>().find("--resume") != std::string::npos);
  EXPECT_NE(log["invocations"][1]["command"].get<std::string>().find("--resume"), std::string::npos);
  std::set<int> kept, ran;
  for (const auto& st : log["invocations"][1]["steps"])
    if (st["step"] == "ratslam: cpu") {
      for (int k : st.value("runs_kept", json::array())) kept.insert(k);
      for (int k : st.value("runs_run", json::array())) ran.insert(k);
    }
  EXPECT_TRUE(kept.count(0)) << log.dump(1);  // the first run was complete when the signal came
  std::set<int> all = kept;
  all.insert(ran.begin(), ran.end());
  EXPECT_EQ(all, (std::set<int>{0, 1, 2, 3}));
  for (int k : kept) EXPECT_FALSE(ran.count(k));
  std::string md2 = adequa::read_text_file(out / "report.md");
  EXPECT_NE(md2.find("Total wall time of the 2 invocation(s)"), std::string::npos) << md2;
  EXPECT_NE(md2.find("| 1 | `" + log["invocations"][0]["command"].get<std::string>() + "` |"), std::string::npos) << md2;
  EXPECT_NE(md2.find("| interrupted |"), std::string::npos);
  EXPECT_EQ(md2.find("**interrupted**"), std::string::npos);  // the last invocation completed

  // The partitioner's mapping is solved again on --resume: complete runs of it are kept only while
  // it assigns the blocks as those runs did (here the kept runs are made to disagree, as when the
  // other mappings were run again and their times moved the optimum).
  fs::path ps = out / "ratslam" / "partitioned" / "summary.json";
  json stale = adequa::load_json_file(ps);
  const json solved = stale["assignment"];
  stale["assignment"][stale["assignment"].begin().key()] = "a unit of another mapping";
  adequa::write_file_atomic(ps, adequa::dump_pretty(stale));
  Result third = run_adequa(args + " --resume");
  ASSERT_EQ(third.code, 0) << third.err;
  EXPECT_NE(third.err.find("the mapping changed since the kept runs"), std::string::npos) << third.err;
  log = adequa::load_json_file(out / "reproduce_log.json");
  ASSERT_EQ(log["invocations"].size(), 3u);
  for (const auto& st : log["invocations"][2]["steps"]) {
    if (st["step"] == "ratslam: partitioned") {
      EXPECT_EQ(st["action"], "ran") << st.dump();
    }
    if (st["step"] == "ratslam: cpu") {
      EXPECT_EQ(st["action"], "reused") << st.dump();
    }
  }
  EXPECT_EQ(adequa::load_json_file(ps)["assignment"], solved);
  EXPECT_EQ(adequa::load_json_file(ps)["runs_complete"], 4);
}

// On a terminal the progress line names the step (study, mapping, run k/n) and the time left; off
// a terminal it stays silent.
TEST(ReportCommand, ProgressLineOnATerminalOnly) {
  if (std::system("script --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "no script(1) to run under a terminal";
  fs::path out = tmp_root() / "progress";
  json plan = adequa::load_json_file(tiny_plan(false));
  plan["studies"][0]["modes"] = {"cpu", "multicore"};
  fs::path plan_file = tmp_root() / "plan-progress.json";
  adequa::write_file_atomic(plan_file, adequa::dump_pretty(plan));
  std::string args = "reproduce --runs 2 --frames 6 --warmup 0 --no-profile --only ratslam --scenario " + cpu_platform() + " --plan " +
                     plan_file.string() + " --out " + out.string();
  fs::path tty_log = tmp_root() / "tty.txt";
  std::string cmd = "script -qefc '" + std::string(ADEQUA_BINARY) + " " + args + "' /dev/null >" + tty_log.string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << adequa::read_text_file(tty_log);
  std::string tty = adequa::read_text_file(tty_log);
  // (The bar redraws at most every 100 ms, so which runs of these tiny sessions show is timing.)
  EXPECT_NE(tty.find("ratslam cpu run "), std::string::npos) << tty;
  EXPECT_NE(tty.find("ratslam multicore run 2/2 · all: ~"), std::string::npos) << tty;  // the cpu runs are timed by then
  EXPECT_NE(tty.find(" left ["), std::string::npos) << tty;
  EXPECT_NE(tty.find("/12 frames"), std::string::npos) << tty;  // one bar per mapping: its runs x frames
}

// Issue 23: `reproduce --resume` checks each step's inputs (the protocol, the dataset, the
// mapping...) against those its kept runs were made with; a step whose inputs changed is redone
// from the start, never mixed with the new protocol.
TEST(ReportCommand, ResumeRedoesAStepWhoseInputsChanged) {
  fs::path out = tmp_root() / "inputs_changed";
  json plan = adequa::load_json_file(tiny_plan(false));
  plan["studies"][0]["modes"] = {"cpu"};
  fs::path plan_file = tmp_root() / "plan-inputs.json";
  adequa::write_file_atomic(plan_file, adequa::dump_pretty(plan));
  auto args = [&](int frames) {
    return "reproduce --runs 2 --frames " + std::to_string(frames) + " --warmup 0 --quiet --no-profile --only ratslam --scenario " +
           cpu_platform() + " --plan " + plan_file.string() + " --out " + out.string();
  };
  Result first = run_adequa(args(6));
  ASSERT_EQ(first.code, 0) << first.err;
  const fs::path cpu = out / "ratslam" / "cpu";
  EXPECT_EQ(adequa::load_json_file(cpu / "summary.json")["frames"], 6);
  auto cpu_step = [&](int invocation) {
    json log = adequa::load_json_file(out / "reproduce_log.json");
    for (const auto& st : log["invocations"][invocation]["steps"])
      if (st["step"] == "ratslam: cpu") return st;
    return json();
  };

  Result changed = run_adequa(args(7) + " --resume");
  ASSERT_EQ(changed.code, 0) << changed.err;
  EXPECT_NE(changed.err.find("ratslam: cpu: redone from the start: "), std::string::npos) << changed.err;
  EXPECT_NE(changed.err.find("--frames"), std::string::npos) << changed.err;
  json s = adequa::load_json_file(cpu / "summary.json");
  EXPECT_EQ(s["frames"], 7);
  EXPECT_EQ(s["runs_complete"], 2);
  EXPECT_FALSE(s.contains("resumed_from_run"));  // a new session, not a continued one
  for (const auto& r : adequa::report::parse_records(adequa::read_text_file(cpu / "records.csv"), "records.csv"))
    EXPECT_LT(r.run, 2);
  json step = cpu_step(1);
  EXPECT_EQ(step["action"], "ran") << step.dump();
  ASSERT_TRUE(step.contains("redone_because")) << step.dump();
  EXPECT_NE(std::find(step["redone_because"].begin(), step["redone_because"].end(), json("frames")), step["redone_because"].end());

  // The same inputs again: the step is kept.
  Result same = run_adequa(args(7) + " --resume");
  ASSERT_EQ(same.code, 0) << same.err;
  EXPECT_EQ(same.err.find("redone from the start"), std::string::npos) << same.err;
  EXPECT_EQ(cpu_step(2)["action"], "reused") << cpu_step(2).dump();
}

// Issue 17, item 7: the README's headline tables are the checked-in reference results' own
// tables/headline.md, pasted between `<!-- headline: FOLDER -->` and `<!-- /headline -->`, never
// typed by hand: this fails when a reference folder is regenerated and the README is not.
TEST(Readme, HeadlineBlocksAreTheReferenceResults) {
  const fs::path root = ADEQUA_SOURCE_DIR;
  const std::string readme = adequa::read_text_file(root / "README.md");
  const std::string open = "<!-- headline: ", close = "<!-- /headline -->";
  int blocks = 0;
  for (std::size_t at = readme.find(open); at != std::string::npos; at = readme.find(open, at + 1)) {
    const std::size_t name_end = readme.find(" -->", at);
    ASSERT_NE(name_end, std::string::npos);
    const std::string folder = readme.substr(at + open.size(), name_end - at - open.size());
    const std::size_t body = readme.find('\n', name_end) + 1, end = readme.find(close, body);
    ASSERT_NE(end, std::string::npos) << "no " << close << " after the block of " << folder;
    const fs::path file = root / folder / "tables" / "headline.md";
    ASSERT_TRUE(fs::exists(file)) << file;
    EXPECT_EQ(readme.substr(body, end - body), adequa::read_text_file(file))
        << "README.md's headline block of " << folder << " differs from " << file << ": paste the file";
    ++blocks;
  }
  EXPECT_GE(blocks, 1) << "README.md quotes no reference folder's headline";
}
