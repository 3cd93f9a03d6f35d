// The parser on real callgrind output, generated at test time (callgrind-format.md §12).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "harness/util/error.hpp"
#include "partitioner/callgrind/parser.hpp"
#include "tests/callgrind/fixtures.hpp"
#include "tests/callgrind/programs.hpp"

namespace cg = adequa::callgrind;
namespace cgt = adequa::callgrind::testing;
namespace fs = std::filesystem;

namespace {

#define REQUIRE_TOOLS() \
  if (!cgt::have_tools()) GTEST_SKIP() << "needs c++, valgrind and callgrind_annotate"

std::vector<cg::Part> parts_of(const fs::path& f) {
  std::vector<cg::Part> out;
  cg::parse_file(f, [&](cg::Part&& p) { out.push_back(std::move(p)); });
  return out;
}

// Σ self == totals: for every event of every part (also checked inside the parser).
void expect_totals_match(const std::vector<cg::Part>& parts) {
  ASSERT_FALSE(parts.empty());
  for (const auto& p : parts) {
    ASSERT_TRUE(p.info.has_totals) << p.info.file;
    cg::Costs sum = p.table.self_total();
    ASSERT_EQ(sum.size(), p.table.events.size());
    for (std::size_t i = 0; i < sum.size(); ++i) EXPECT_EQ(sum[i], i < p.info.totals.size() ? p.info.totals[i] : 0) << p.table.events[i];
  }
}

const cg::Function* find(const cg::CostTable& t, const std::string& name) {
  for (const auto& f : t.functions)
    if (f.name == name) return &f;
  return nullptr;
}

std::size_t index_of(const cg::CostTable& t, const std::string& name) {
  for (std::size_t i = 0; i < t.functions.size(); ++i)
    if (t.functions[i].name == name) return i;
  return std::size_t(-1);
}

const cg::CallEdge* edge(const cg::CostTable& t, const std::string& from, const std::string& to) {
  std::size_t a = index_of(t, from), b = index_of(t, to);
  for (const auto& e : t.edges)
    if (e.caller == a && e.callee == b) return &e;
  return nullptr;
}

// Self cost of every function equals callgrind_annotate's exclusive figure (summed per
// undecorated name: annotate lists recursion levels and fi= files as separate entries).
void expect_matches_annotate(const fs::path& file) {
  cg::Loaded L = cg::load_files({file});
  cgt::AnnotateResult A = cgt::annotate(file);
  ASSERT_EQ(A.events, L.table.events);
  std::map<std::string, cg::Costs> mine;
  for (const auto& f : L.table.functions) {
    auto& m = mine[f.name];
    if (m.empty()) m.assign(f.self.size(), 0);
    for (std::size_t i = 0; i < f.self.size(); ++i) m[i] += f.self[i];
  }
  std::map<std::string, std::vector<unsigned long long>> theirs;
  for (const auto& [key, costs] : A.functions) {
    std::string name = cg::undecorate(key.substr(0, key.rfind(" [")));
    auto& t = theirs[name];
    if (t.empty()) t.assign(costs.size(), 0);
    for (std::size_t i = 0; i < costs.size(); ++i) t[i] += costs[i];
  }
  std::size_t compared = 0;
  for (const auto& [name, costs] : mine) {
    bool nonzero = false;
    for (auto c : costs) nonzero = nonzero || c;
    auto it = theirs.find(name);
    if (!nonzero) continue;  // annotate omits functions without self cost
    ASSERT_NE(it, theirs.end()) << name;
    for (std::size_t i = 0; i < costs.size(); ++i) EXPECT_EQ(costs[i], it->second[i]) << name << " " << L.table.events[i];
    ++compared;
  }
  EXPECT_EQ(compared, theirs.size());
  // Σ of annotate's exclusive figures = our Σ self (its PROGRAM TOTALS line repeats the
  // unreliable summary: header, §11, so it is not compared).
  cg::Costs tot = L.table.self_total();
  std::vector<unsigned long long> sum(tot.size(), 0);
  for (const auto& [name, c] : theirs)
    for (std::size_t i = 0; i < c.size() && i < sum.size(); ++i) sum[i] += c[i];
  for (std::size_t i = 0; i < tot.size(); ++i) EXPECT_EQ(tot[i], sum[i]) << L.table.events[i];
}

}  // namespace

TEST(CallgrindFixtures, RecursionTotalsAnnotateAndInclusiveCosts) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("recursion", cgt::kRecursion);
  fs::path out = cgt::profile_program(exe, "--cache-sim=yes", "full");
  auto parts = parts_of(out);
  expect_totals_match(parts);
  expect_matches_annotate(out);

  cg::Loaded L = cg::load_files({out});
  const cg::CostTable& t = L.table;
  ASSERT_EQ(t.events.size(), 9u);
  const cg::Function* fib = find(t, "fib(int)");
  ASSERT_NE(fib, nullptr);
  // fib(10) makes 177 calls: 1 from region(), 176 recursive, whatever the recursion levels.
  EXPECT_EQ(fib->calls, 1u);
  EXPECT_EQ(fib->recursive_calls, 176u);
  EXPECT_FALSE(fib->decorated.empty());  // "fib(int)'2" was merged in
  auto incl = t.inclusive();
  // Hand-checked tree: region is called once from main and fib once from region, so their
  // inclusive costs equal the costs carried by those call edges, for every event.
  const cg::CallEdge* main_region = edge(t, "main", "region()");
  const cg::CallEdge* region_fib = edge(t, "region()", "fib(int)");
  const cg::CallEdge* region_b = edge(t, "region()", "blockB(int)");
  ASSERT_TRUE(main_region && region_fib && region_b);
  EXPECT_EQ(main_region->count, 1u);
  for (std::size_t e = 0; e < t.events.size(); ++e) {
    EXPECT_EQ(incl[index_of(t, "region()")][e], main_region->inclusive[e]) << t.events[e];
    EXPECT_EQ(incl[index_of(t, "fib(int)")][e], region_fib->inclusive[e]) << t.events[e];
    EXPECT_EQ(incl[index_of(t, "blockB(int)")][e], region_b->inclusive[e]) << t.events[e];
    EXPECT_EQ(incl[index_of(t, "fib(int)")][e], fib->self[e]);  // a leaf apart from itself
    EXPECT_LE(incl[index_of(t, "main")][e], L.table.self_total()[e]);
  }
  // blockB(500) runs its loop 500 times: well over 500 instructions, under 50 per iteration.
  EXPECT_GT(find(t, "blockB(int)")->self[0], 500u);
  EXPECT_LT(find(t, "blockB(int)")->self[0], 500u * 50);
}

TEST(CallgrindFixtures, ToggleCollectRegionEqualsInclusiveCost) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("recursion", cgt::kRecursion);
  fs::path full = cgt::profile_program(exe, "--cache-sim=yes", "full");
  fs::path region = cgt::profile_program(exe, "--cache-sim=yes '--toggle-collect=region()'", "region");
  cg::Loaded F = cg::load_files({full}), R = cg::load_files({region});
  // Everything collected lies inside region(): its total is region's inclusive Ir in the full run.
  auto inclF = F.table.inclusive();
  std::uint64_t region_ir = inclF[index_of(F.table, "region()")][0];
  EXPECT_EQ(R.table.self_total()[0], region_ir);
  EXPECT_EQ(find(R.table, "fib(int)")->self[0], find(F.table, "fib(int)")->self[0]);
  const cg::Function* m = find(R.table, "main");  // on the stack, but collected only inside region
  EXPECT_TRUE(m == nullptr || m->self[0] == 0);
}

TEST(CallgrindFixtures, DumpInstrAndJumpsAndDecorationsGiveTheSameFunctionCosts) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("recursion", cgt::kRecursion);
  fs::path base = cgt::profile_program(exe, "--cache-sim=yes", "full");
  cg::Loaded B = cg::load_files({base});
  for (const std::string opts : {"--cache-sim=yes --dump-instr=yes", "--cache-sim=yes --dump-instr=yes --dump-line=no",
                                 "--cache-sim=yes --collect-jumps=yes --dump-instr=yes", "--cache-sim=yes --separate-recs=3 --separate-callers=2",
                                 "--cache-sim=yes --compress-strings=no --compress-pos=no"}) {
    SCOPED_TRACE(opts);
    fs::path f = cgt::profile_program(exe, opts, std::to_string(std::hash<std::string>{}(opts)));
    auto parts = parts_of(f);
    expect_totals_match(parts);
    if (opts.find("dump-instr=yes --dump-line=no") != std::string::npos) {
      EXPECT_EQ(parts[0].info.positions, std::vector<std::string>{"instr"});
    } else if (opts.find("dump-instr") != std::string::npos) {
      EXPECT_EQ(parts[0].info.positions, (std::vector<std::string>{"instr", "line"}));
    }
    cg::Loaded L = cg::load_files({f});
    for (const char* fn : {"fib(int)", "blockB(int)", "region()", "main"}) {
      ASSERT_NE(find(L.table, fn), nullptr) << fn;
      EXPECT_EQ(find(L.table, fn)->self, find(B.table, fn)->self) << fn;
      EXPECT_EQ(find(L.table, fn)->calls, find(B.table, fn)->calls) << fn;
    }
    EXPECT_EQ(find(L.table, "fib(int)")->recursive_calls, 176u);
    if (opts.find("dump-line=no") == std::string::npos) expect_matches_annotate(f);
  }
}

TEST(CallgrindFixtures, SeparateThreadsFileSet) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("threads", cgt::kThreads);
  fs::path base = cgt::profile_program(exe, "--separate-threads=yes", "threads");
  ASSERT_TRUE(fs::exists(base));
  EXPECT_EQ(fs::file_size(base), 0u);  // the empty base file (§11)
  auto files = cg::profile_files(base);
  // main plus the workers; valgrind reuses the id of a thread that has ended, so two workers may
  // share a file.
  ASSERT_GE(files.size(), 2u);
  ASSERT_LE(files.size(), 4u);
  std::uint64_t worker_ir = 0, worker_calls = 0;
  std::set<int> threads;
  for (const auto& f : files) {
    auto parts = parts_of(f);
    expect_totals_match(parts);
    for (const auto& p : parts) {
      threads.insert(p.info.thread);
      if (const cg::Function* w = find(p.table, "worker(int)")) {
        worker_ir += w->self[0];
        worker_calls += w->calls;
      }
    }
    expect_matches_annotate(f);
  }
  EXPECT_EQ(threads.size(), files.size());
  EXPECT_EQ(worker_calls, 3u);
  EXPECT_EQ(worker_ir % 3, 0u);  // identical work in each thread
  EXPECT_GT(worker_ir, 3u * 20000 * 3);
  // An empty file alone is an error; the set skips it.
  EXPECT_THROW(parts_of(base), adequa::InputError);
}

TEST(CallgrindFixtures, InlinedCodeFromAnotherFileStaysWithItsFunction) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("inline", cgt::kInline, "-O2 -g");
  fs::path out = cgt::profile_program(exe, "--cache-sim=yes", "inline");
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(text.find("\nfi=") != std::string::npos || text.find("\nfe=") != std::string::npos) << "no inlined file markers";
  expect_totals_match(parts_of(out));
  expect_matches_annotate(out);
  cg::Loaded L = cg::load_files({out});
  const cg::Function* u = find(L.table, "user_a(int)");
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(find(L.table, "mix(int, int)"), nullptr);  // inlined: no function of its own
  EXPECT_GT(u->self[0], 1000u * 3);                    // the loop ran inside user_a
  EXPECT_FALSE(u->file.empty());
}

TEST(CallgrindFixtures, ManyFunctionsCompressedAndUncompressedAgree) {
  REQUIRE_TOOLS();
  fs::path exe = cgt::build_program("many", cgt::many_functions(300));
  fs::path c = cgt::profile_program(exe, "", "compressed");
  fs::path u = cgt::profile_program(exe, "--compress-strings=no --compress-pos=no", "uncompressed");
  expect_totals_match(parts_of(c));
  expect_matches_annotate(c);
  cg::Loaded C = cg::load_files({c}), U = cg::load_files({u});
  int found = 0;
  for (int i = 0; i < 300; ++i) {
    std::string name = "many_f" + std::to_string(i) + "(int)";
    const cg::Function* a = find(C.table, name);
    const cg::Function* b = find(U.table, name);
    ASSERT_TRUE(a && b) << name;
    EXPECT_EQ(a->self, b->self) << name;
    EXPECT_EQ(a->calls, 1u) << name;
    ++found;
  }
  EXPECT_EQ(found, 300);
  EXPECT_EQ(find(C.table, "main")->self, find(U.table, "main")->self);
}
