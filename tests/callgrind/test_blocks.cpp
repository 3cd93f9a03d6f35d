// Attribution to blocks, Table I, profile merging and the function-pattern map.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <cmath>
#include <numeric>

#include "harness/util/error.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "tests/callgrind/fixtures.hpp"
#include "tests/callgrind/programs.hpp"

namespace cg = adequa::callgrind;
namespace cgt = adequa::callgrind::testing;
namespace fs = std::filesystem;

namespace {

fs::path write(const std::string& name, const std::string& text) {
  fs::path p = cgt::work_dir() / name;
  std::ofstream(p) << text;
  return p;
}

// Three block invocations in three parts plus the empty termination part, as our observer and
// `--combine-dumps=yes` write them.
std::string block_file() {
  auto part = [](int n, const std::string& block, const std::string& body, const std::string& totals) {
    return "part: " + std::to_string(n) + "\ndesc: Trigger: Client Request: block:" + block + "\npositions: line\nevents: Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw\n" + body +
           "totals: " + totals + "\n\n";
  };
  return "# callgrind format\nversion: 1\ncreator: callgrind-3.19.0\npid: 42\ncmd:  adequa run\n" +
         part(1, "FB1", "ob=(1) /x\nfl=(1) a.cpp\nfn=(1) lv()\n1 600 200 100 1 2 3 1 2 3\ncfn=(2) memcpy\ncalls=2 0\n1 100 50 50\nfn=(2)\n0 100 50 50\n", "700 250 150 1 2 3 1 2 3") +
         part(2, "FB2", "ob=(1)\nfl=(1)\nfn=(3) pc()\n1 250 50 100\n", "250 50 100") +
         part(3, "FB1", "ob=(1)\nfl=(1)\nfn=(1)\n1 50 0 50\n", "50 0 50") +
         "part: 4\ndesc: Trigger: Program termination\nevents: Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw\nsummary: 18446744073709531226\ntotals: 0\n";
}

}  // namespace

TEST(CallgrindBlocks, PartsGiveExactBlockCostsAndTableOneAddsTo100) {
  fs::path f = write("blocks.out", block_file());
  cg::Attribution a = cg::attribute_by_parts({f});
  ASSERT_EQ(a.blocks.size(), 2u);
  EXPECT_EQ(a.parts, 4u);
  EXPECT_EQ(a.blocks[0].id, "FB1");
  EXPECT_EQ(a.blocks[0].invocations, 2u);
  EXPECT_EQ(a.blocks[0].events[0], 750u);  // 600 + 100 (memcpy, called inside FB1) + 50
  EXPECT_EQ(a.blocks[1].events[0], 250u);
  EXPECT_EQ(a.total[0], 1000u);
  EXPECT_EQ(a.unattributed, cg::Costs(9, 0));

  adequa::Profile p = cg::to_profile(a, {{"FB1", "Local view"}, {"FB2", "Pose cells"}}, {{"frames", 2}});
  EXPECT_EQ(p.blocks["FB1"].group, "Local view");
  EXPECT_EQ(p.blocks["FB1"].calls, 2u);
  EXPECT_EQ(p.blocks["FB1"].functions["lv()"]["Ir"], 650u);
  EXPECT_EQ(p.blocks["FB1"].functions["memcpy"]["Dr"], 50u);
  EXPECT_EQ(p.blocks["FB1"].extra["function_inclusive"]["lv()"]["Ir"].get<std::uint64_t>(), 750u);
  EXPECT_EQ(p.blocks["FB1"].extra["function_calls"]["memcpy"].get<std::uint64_t>(), 2u);
  EXPECT_NEAR(p.blocks["FB1"].extra["shares"]["Ir"].get<double>(), 100.0 * 750 / 1000, 1e-9);
  EXPECT_NEAR(p.blocks["FB1"].extra["miss_rates"]["D1_read"].get<double>(), 100.0 * 2 / 250, 1e-9);

  cg::Table1 t = cg::table1(p, "p");
  ASSERT_EQ(t.blocks.size(), 2u);
  ASSERT_EQ(t.groups.size(), 2u);
  double c = 0, r = 0, w = 0;
  for (const auto& row : t.blocks) c += row.cpu_pct, r += row.reads_pct, w += row.writes_pct;
  EXPECT_NEAR(c, 100.0, 1e-9);
  EXPECT_NEAR(r, 100.0, 1e-9);
  EXPECT_NEAR(w, 100.0, 1e-9);
  EXPECT_NEAR(t.blocks[0].cpu_pct, 75.0, 1e-9);
  EXPECT_NEAR(t.blocks[1].cpu_pct, 25.0, 1e-9);
  EXPECT_NEAR(t.blocks[0].writes_pct + t.blocks[1].writes_pct, 100.0, 1e-9);  // 66.67 + 33.33: rounded to add to 100
  EXPECT_NEAR(t.blocks[0].reads_pct, 83.33, 1e-9);
  EXPECT_NEAR(t.blocks[0].writes_pct, 200.0 / 3, 0.01);
  std::string md = cg::table1_markdown(t, "Table I");
  EXPECT_NE(md.find("| FB1 | Local view | 75.00 | 83.33 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| **total** | | 100.00 | 100.00 | 100.00 |"), std::string::npos) << md;
  std::string csv = cg::table1_csv(t);
  EXPECT_NE(csv.find("block,FB1,Local view,75.00,83.33,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("group,Pose cells,Pose cells,25.00,"), std::string::npos) << csv;

  // The profile round-trips through adequa.profile/1.
  adequa::Profile back = adequa::Profile::from_json(p.to_json(), "p.json");
  EXPECT_EQ(back.blocks["FB1"].events, p.blocks["FB1"].events);
  EXPECT_EQ(back.blocks["FB1"].functions, p.blocks["FB1"].functions);
}

TEST(CallgrindBlocks, GroupsSumTheirBlocks) {
  adequa::Profile p;
  auto add = [&](const std::string& id, const std::string& g, std::uint64_t ir) {
    p.blocks[id].group = g;
    p.blocks[id].events = {{"Ir", ir}, {"Dr", ir / 2}, {"Dw", ir / 4}};
  };
  add("FB1", "Local view", 300);
  add("FB2", "Pose cells", 100);
  add("FB3", "Pose cells", 200);
  add("FB4", "Experience map", 50);
  add("FB5", "Experience map", 350);
  cg::Table1 t = cg::table1(p, "p");
  ASSERT_EQ(t.groups.size(), 3u);
  EXPECT_EQ(t.groups[0].name, "Local view");
  EXPECT_EQ(t.groups[1].ir, 300u);
  EXPECT_NEAR(t.groups[2].cpu_pct, 40.0, 1e-9);
  double s = 0;
  for (const auto& g : t.groups) s += g.cpu_pct;
  EXPECT_NEAR(s, 100.0, 1e-9);
  // A profile without callgrind events has no Table I.
  adequa::Profile q;
  q.blocks["X"].time_ms["cpu"].mean = 1;
  EXPECT_THROW(cg::table1(q, "q.json"), adequa::InputError);
}

TEST(CallgrindBlocks, HarnessIoBlocksStayOutOfTheShares) {
  // The dataset reader and the output collector are the harness's, not the algorithm's: the
  // paper's FBs add to 100 % alone, and the I/O rows say what the harness cost beside them.
  fs::path f = write("blocks_io.out", block_file());
  adequa::Profile p = cg::to_profile(cg::attribute_by_parts({f}), {{"FB1", "Input"}, {"FB2", "Pose cells"}}, {{"frames", 2}}, {"FB1"});
  EXPECT_TRUE(p.blocks["FB1"].io);
  EXPECT_FALSE(p.blocks["FB2"].io);
  EXPECT_NEAR(p.blocks["FB2"].extra["shares"]["Ir"].get<double>(), 100.0, 1e-9);
  EXPECT_NEAR(p.blocks["FB1"].extra["shares_of_all"]["Ir"].get<double>(), 75.0, 1e-9);
  EXPECT_FALSE(p.blocks["FB1"].extra.contains("shares"));
  cg::Table1 t = cg::table1(p, "p");
  ASSERT_EQ(t.blocks.size(), 1u);
  ASSERT_EQ(t.groups.size(), 1u);
  ASSERT_EQ(t.io.size(), 1u);
  EXPECT_EQ(t.blocks[0].name, "FB2");
  EXPECT_NEAR(t.blocks[0].cpu_pct, 100.0, 1e-9);
  EXPECT_EQ(t.total_ir, 250u);
  EXPECT_NEAR(t.io[0].cpu_pct, 75.0, 1e-9);
  const std::string md = cg::table1_markdown(t, "Table I");
  EXPECT_NE(md.find("## Harness I/O"), std::string::npos) << md;
  EXPECT_NE(md.find("| FB1 | Input | 75.00 |"), std::string::npos) << md;
  EXPECT_NE(cg::table1_csv(t).find("io,FB1,Input,75.00,"), std::string::npos);
  EXPECT_EQ(cg::table1_json(t)["io"][0]["name"], "FB1");
  // The flag survives the file and a merge.
  adequa::Profile back = adequa::Profile::from_json(p.to_json(), "p.json");
  EXPECT_TRUE(back.blocks["FB1"].io);
  adequa::Profile m = cg::merge_profiles({p, back}, {"a", "b"});
  EXPECT_TRUE(m.blocks["FB1"].io);
  EXPECT_NEAR(cg::table1(m, "m").blocks[0].cpu_pct, 100.0, 1e-9);
}

TEST(CallgrindBlocks, MergeSumsEventsAndRecomputesShares) {
  fs::path f = write("blocks2.out", block_file());
  adequa::Profile a = cg::to_profile(cg::attribute_by_parts({f}), {}, {{"frames", 2}, {"dataset", "d1"}});
  adequa::Profile b = a;
  b.blocks["FB2"].events["Ir"] = 1050;  // a second dataset where FB2 is heavier
  b.meta["dataset"] = "d2";
  a.blocks["FB1"].time_ms["cpu"] = {2.0, 1.0, 3};
  b.blocks["FB1"].time_ms["cpu"] = {4.0, 1.0, 3};
  adequa::Profile m = cg::merge_profiles({a, b}, {"a.json", "b.json"});
  EXPECT_EQ(m.blocks["FB1"].events["Ir"], 1500u);
  EXPECT_EQ(m.blocks["FB2"].events["Ir"], 1300u);
  EXPECT_EQ(m.blocks["FB1"].calls, 4u);
  EXPECT_EQ(m.blocks["FB1"].functions["lv()"]["Ir"], 1300u);
  EXPECT_NEAR(m.blocks["FB1"].extra["shares"]["Ir"].get<double>(), 100.0 * 1500 / 2800, 1e-9);
  EXPECT_EQ(m.meta["frames"].get<int>(), 4);
  EXPECT_EQ(m.meta["datasets"].size(), 2u);
  EXPECT_EQ(m.meta["sources"].size(), 2u);
  const auto& t = m.blocks["FB1"].time_ms["cpu"];
  EXPECT_EQ(t.n, 6u);
  EXPECT_NEAR(t.mean, 3.0, 1e-12);
  // pooled: ((2*1 + 2*1) + 3*1 + 3*1) / 5 = 2 -> std sqrt(2)
  EXPECT_NEAR(t.std, std::sqrt(2.0), 1e-12);
}

TEST(CallgrindBlocks, NoBlockPartsIsAnError) {
  fs::path f = write("noblocks.out", "creator: callgrind-3.19.0\nevents: Ir\nfn=(1) f\n1 2\ntotals: 2\n");
  try {
    cg::attribute_by_parts({f});
    FAIL();
  } catch (const adequa::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("none triggered by a block dump"), std::string::npos);
  }
}

TEST(CallgrindBlocks, GlobPatterns) {
  EXPECT_TRUE(cg::glob_match("fib*", "fib(int)"));
  EXPECT_TRUE(cg::glob_match("*::process(*)", "LocalView::process(int)"));
  EXPECT_TRUE(cg::glob_match("f?b(int)", "fib(int)"));
  EXPECT_FALSE(cg::glob_match("fib", "fib(int)"));
  EXPECT_TRUE(cg::glob_match("*", ""));
}

TEST(CallgrindBlocks, FunctionMapOnARealProgram) {
  if (!cgt::have_tools()) GTEST_SKIP() << "needs c++ and valgrind";
  fs::path exe = cgt::build_program("recursion", cgt::kRecursion);
  fs::path out = cgt::profile_program(exe, "--cache-sim=yes", "full");
  fs::path map = write("map.json", R"J({"format": "adequa.callgrind-blocks/1", "blocks": [
      {"id": "REGION", "group": "all", "functions": ["region()"]},
      {"id": "FIB", "group": "recursion", "functions": ["fib*"]}]})J");
  cg::Loaded L = cg::load_files({out});
  cg::Attribution a = cg::attribute_by_map(L, cg::load_block_map(map));
  ASSERT_EQ(a.blocks.size(), 2u);
  auto incl = L.table.inclusive();
  std::uint64_t region = 0, fib = 0;
  for (std::size_t i = 0; i < L.table.functions.size(); ++i) {
    if (L.table.functions[i].name == "region()") region = incl[i][0];
    if (L.table.functions[i].name == "fib(int)") fib = incl[i][0];
  }
  // FIB is nested in REGION: REGION keeps region() and blockB, FIB gets fib's inclusive cost.
  EXPECT_EQ(a.blocks[1].events[0], fib);
  EXPECT_EQ(a.blocks[0].events[0], region - fib);
  EXPECT_EQ(a.blocks[1].invocations, 1u);
  EXPECT_EQ(a.unattributed[0], a.total[0] - region);
  // Bad maps are named.
  fs::path bad = write("badmap.json", R"({"format": "adequa.callgrind-blocks/1", "blocks": [{"id": "A", "functions": []}]})");
  EXPECT_THROW(cg::load_block_map(bad), adequa::InputError);
}
