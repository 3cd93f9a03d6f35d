// The callgrind toggle observer under real valgrind, and the `adequa profile` command.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "harness/exec/callgrind_toggle.hpp"
#include "harness/util/json.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "tests/callgrind/fixtures.hpp"
#include "tests/callgrind/programs.hpp"

namespace cg = adequa::callgrind;
namespace cgt = adequa::callgrind::testing;
namespace fs = std::filesystem;

namespace {

__attribute__((noinline)) long block_work_a(int n) {
  long s = 0;
  for (int i = 0; i < n; ++i) s += (i * 7) ^ (s >> 3);
  return s;
}
__attribute__((noinline)) long block_work_b(int n) {
  long s = 1;
  for (int i = 0; i < n; ++i) s = s * 3 + i;
  return s;
}
__attribute__((noinline)) long harness_work(int n) {  // stands for the executor between blocks
  long s = 0;
  for (int i = 0; i < n; ++i) s += i % 13;
  return s;
}

// By substring: the helpers above are "(anonymous namespace)::block_work_a(int) [clone .constprop.0]".
const cg::Function* find(const cg::CostTable& t, const std::string& name) {
  for (const auto& f : t.functions)
    if (f.name.find(name) != std::string::npos) return &f;
  return nullptr;
}

}  // namespace

// Runs only as the child of ObserverChargesOnlyBlocks, under valgrind.
TEST(CallgrindToggle, ChildBody) {
  if (!std::getenv("ADEQUA_CALLGRIND_CHILD")) GTEST_SKIP() << "the valgrind child of CallgrindToggle.ObserverChargesOnlyBlocks";
  ASSERT_TRUE(adequa::callgrind_available());
  adequa::BlockSpec A, B;
  A.id = "A";
  B.id = "B";
  auto obs = adequa::make_callgrind_observer();
  volatile long sink = 0;
  auto invoke = [&](const adequa::BlockSpec& b, std::int64_t frame, bool warm) {
    adequa::BlockEvent e{0, frame, &b, nullptr, 0, 0, -1, warm};
    obs->on_block_begin(e);
    sink = sink + (&b == &A ? block_work_a(1000) : block_work_b(2000));
    obs->on_block_end(e);
  };
  invoke(A, 0, true);  // warm-up: not collected
  for (int f = 1; f <= 3; ++f) {
    invoke(A, f, false);
    sink = sink + harness_work(5000);
    invoke(B, f, false);
  }
  std::thread t([&] { invoke(B, 4, false); });  // collection state is per thread
  t.join();
}

TEST(CallgrindToggle, ObserverChargesOnlyBlocks) {
  if (!cgt::have_tools()) GTEST_SKIP() << "needs valgrind";
  if (std::getenv("ADEQUA_CALLGRIND_CHILD")) GTEST_SKIP();
  fs::path out = cgt::work_dir() / "toggle.out";
  adequa::CallgrindLaunch l;
  l.valgrind = adequa::find_valgrind("");
  l.out_file = out;
  l.log_file = cgt::work_dir() / "toggle.log";
  l.program = {fs::read_symlink("/proc/self/exe").string(), "--gtest_filter=CallgrindToggle.ChildBody"};
  ::setenv("ADEQUA_CALLGRIND_CHILD", "1", 1);
  adequa::CallgrindRunResult r = adequa::run_under_callgrind(l);
  ::unsetenv("ADEQUA_CALLGRIND_CHILD");
  ASSERT_EQ(r.exit_code, 0);
  cg::Attribution a = cg::attribute_by_parts({out});
  ASSERT_EQ(a.blocks.size(), 2u);
  EXPECT_EQ(a.blocks[0].id, "A");
  EXPECT_EQ(a.blocks[0].invocations, 3u);  // the warm-up invocation is not collected
  EXPECT_EQ(a.blocks[1].invocations, 4u);  // 3 on the main thread, 1 on another thread
  EXPECT_EQ(a.unattributed, cg::Costs(a.events.size(), 0));  // nothing outside blocks
  EXPECT_EQ(a.events, cg::kCacheEvents);
  for (const auto& b : a.blocks) EXPECT_EQ(find(b.table, "harness_work(int)"), nullptr) << b.id;
  EXPECT_EQ(find(a.blocks[0].table, "block_work_b(int)"), nullptr);
  EXPECT_EQ(find(a.blocks[1].table, "block_work_a(int)"), nullptr);
  const cg::Function* wa = find(a.blocks[0].table, "block_work_a(int)");
  const cg::Function* wb = find(a.blocks[1].table, "block_work_b(int)");
  ASSERT_TRUE(wa && wb);
  EXPECT_EQ(wa->calls, 3u);
  EXPECT_EQ(wb->calls, 4u);
  EXPECT_EQ(wb->self[0] % 4, 0u);  // four identical invocations
  // Almost all of a block's cost is the block's own code: the toggle's overhead is tiny.
  EXPECT_GT(double(wa->self[0]) / double(a.blocks[0].events[0]), 0.95);
  EXPECT_GT(double(wb->self[0]) / double(a.blocks[1].events[0]), 0.95);
}

// ---- the command --------------------------------------------------------------------------------

namespace {
int run_adequa(const std::string& args, std::string* out = nullptr) { return cgt::run(std::string("'") + ADEQUA_BINARY + "' " + args, out); }
}  // namespace

TEST(CallgrindCommand, ImportBadInputExitsTwoWithLine) {
  fs::path bad = cgt::work_dir() / "bad.out";
  std::ofstream(bad) << "creator: callgrind-3.19.0\nevents: Ir\nfl=(1) a.c\n3 4\ntotals: 4\n";
  std::string out;
  EXPECT_EQ(run_adequa("profile import '" + bad.string() + "'", &out), 2);
  EXPECT_NE(out.find("bad.out:4: found a cost line '3 4' before any fn="), std::string::npos) << out;
  fs::path empty = cgt::work_dir() / "empty.out";
  std::ofstream(empty).flush();
  EXPECT_EQ(run_adequa("profile import '" + empty.string() + "' --functions", &out), 2);
  EXPECT_NE(out.find("empty file"), std::string::npos) << out;
  EXPECT_EQ(run_adequa("profile import '" + (cgt::work_dir() / "missing.out").string() + "'", &out), 2);
  EXPECT_EQ(run_adequa("profile --graph g.json --frames 2 --out x --valgrind /nonexistent/valgrind", &out), 2);
  EXPECT_NE(out.find("--valgrind /nonexistent/valgrind"), std::string::npos) << out;
}

TEST(CallgrindCommand, ProfileSyntheticGraphEndToEnd) {
  if (!cgt::have_tools()) GTEST_SKIP() << "needs valgrind";
  fs::path dir = cgt::work_dir() / "e2e";
  fs::create_directories(dir);
  fs::path g = dir / "g.json";
  ASSERT_EQ(run_adequa("graph synth --blocks 3 --seed 1 --max-mflop 0.2 --max-stream-mib 0.2 --out '" + g.string() + "'"), 0);
  std::string out;
  fs::path prof = dir / "prof";
  int rc = run_adequa("profile --graph '" + g.string() + "' --frames 3 --out '" + prof.string() + "' --json", &out);
  if (rc != 0 && out.find("valgrind cannot run") != std::string::npos)
    GTEST_SKIP() << "this machine's valgrind cannot run the adequa binary: " << out;
  ASSERT_EQ(rc, 0) << out;
  for (const char* f : {"callgrind.out", "profile.json", "table1.md", "table1.csv"}) EXPECT_TRUE(fs::exists(prof / f)) << f;
  for (const auto& e : fs::directory_iterator(prof)) EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos);
  adequa::Profile p = adequa::Profile::load((prof / "profile.json").string());
  ASSERT_EQ(p.blocks.size(), 3u);
  double share = 0;
  for (const auto& [id, b] : p.blocks) {
    EXPECT_EQ(b.calls, 3u) << id;
    EXPECT_GT(b.events.at("Ir"), 0u) << id;
    share += b.extra["shares"]["Ir"].get<double>();
  }
  EXPECT_NEAR(share, 100.0, 1e-9);
  EXPECT_EQ(p.meta["frames"].get<int>(), 3);
  EXPECT_NE(p.meta["valgrind"].get<std::string>().find("valgrind-3"), std::string::npos);
  EXPECT_TRUE(p.meta.contains("machine"));
  // Nothing outside blocks was collected: harness overhead is charged to no block.
  EXPECT_EQ(p.meta["unattributed"]["Ir"].get<std::uint64_t>(), 0u);
  // The raw file re-imports to the same block costs, and opens in callgrind_annotate.
  ASSERT_EQ(run_adequa("profile import '" + (prof / "callgrind.out").string() + "' --json", &out), 0) << out;
  adequa::json j = adequa::json::parse(out);
  for (const auto& [id, b] : p.blocks) EXPECT_EQ(j["blocks"][id]["events"]["Ir"].get<std::uint64_t>(), b.events.at("Ir"));
  EXPECT_EQ(cgt::run("callgrind_annotate '" + (prof / "callgrind.out").string() + "'"), 0);
  // The one-part sum of all blocks: block costs plus the observer callbacks taken out of them.
  ASSERT_TRUE(fs::exists(prof / "callgrind.blocks.out"));
  cgt::AnnotateResult ann = cgt::annotate(prof / "callgrind.blocks.out");
  std::uint64_t blocks_ir = p.meta["harness_excluded"]["Ir"].get<std::uint64_t>();
  for (const auto& [id, b] : p.blocks) {
    blocks_ir += b.events.at("Ir");
    EXPECT_TRUE(fs::exists(prof / ("callgrind.block-" + id + ".out"))) << id;
  }
  ASSERT_FALSE(ann.totals.empty());
  EXPECT_EQ(ann.totals[0], blocks_ir);
  // Merging a profile with itself doubles the events and keeps the shares.
  fs::path merged = dir / "merged";
  ASSERT_EQ(run_adequa("profile merge '" + (prof / "profile.json").string() + "' '" + (prof / "profile.json").string() + "' --out '" + merged.string() + "'", &out), 0) << out;
  adequa::Profile m = adequa::Profile::load((merged / "profile.json").string());
  for (const auto& [id, b] : p.blocks) {
    EXPECT_EQ(m.blocks[id].events["Ir"], 2 * b.events.at("Ir"));
    EXPECT_NEAR(m.blocks[id].extra["shares"]["Ir"].get<double>(), b.extra.at("shares")["Ir"].get<double>(), 1e-9);
  }
  EXPECT_EQ(m.meta["frames"].get<int>(), 6);
  ASSERT_EQ(run_adequa("profile table '" + (merged / "profile.json").string() + "'", &out), 0);
  EXPECT_NE(out.find("| **total** | | 100.00 | 100.00 | 100.00 |"), std::string::npos) << out;
}

TEST(CallgrindCommand, ImportFunctionsJson) {
  if (!cgt::have_tools()) GTEST_SKIP() << "needs c++ and valgrind";
  fs::path exe = cgt::build_program("recursion", cgt::kRecursion);
  fs::path f = cgt::profile_program(exe, "--cache-sim=yes", "full");
  std::string out;
  ASSERT_EQ(run_adequa("profile import '" + f.string() + "' --functions --json", &out), 0) << out;
  adequa::json j = adequa::json::parse(out);
  EXPECT_EQ(j["format"], "adequa.callgrind-functions/1");
  EXPECT_EQ(j["events"].size(), 9u);
  bool fib = false;
  std::uint64_t sum = 0;
  for (const auto& fn : j["functions"]) {
    sum += fn["self"]["Ir"].get<std::uint64_t>();
    if (fn["name"] == "fib(int)") {
      fib = true;
      EXPECT_EQ(fn["calls"], 1);
      EXPECT_EQ(fn["inclusive"]["Ir"], fn["self"]["Ir"]);
      EXPECT_NE(fn["file"].get<std::string>().find("recursion.cpp"), std::string::npos);
    }
  }
  EXPECT_TRUE(fib);
  EXPECT_EQ(sum, j["totals"]["Ir"].get<std::uint64_t>());
  ASSERT_EQ(run_adequa("profile import '" + f.string() + "' --functions --limit 0", &out), 0) << out;
  EXPECT_NE(out.find("fib(int)"), std::string::npos);
}
