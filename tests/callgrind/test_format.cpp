// The parser on hand-written inputs: the format's rules (callgrind-format.md §2–§8) and every
// kind of bad input, each an InputError naming the line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "harness/util/error.hpp"
#include "partitioner/callgrind/parser.hpp"
#include "partitioner/callgrind/writer.hpp"
#include "tests/callgrind/fixtures.hpp"

namespace cg = adequa::callgrind;
namespace fs = std::filesystem;

namespace {

std::vector<cg::Part> parse(const std::string& text) {
  std::vector<cg::Part> out;
  cg::parse_text(text, "t.out", [&](cg::Part&& p) { out.push_back(std::move(p)); });
  return out;
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const adequa::InputError& e) {
    return e.what();
  }
  return "";
}

const cg::Function& fn(const cg::CostTable& t, const std::string& name) {
  for (const auto& f : t.functions)
    if (f.name == name) return f;
  throw std::runtime_error("no function " + name);
}

// The constructed fragment of callgrind-format.md §4, with a call to blockB, shared ID pools
// (fn=(15) refers to a name defined by cfn=) and a recursion level.
const char* kFragment = R"(# callgrind format
version: 1
creator: callgrind-3.19.0
positions: line
events: Ir
summary: 18446744073709531226

fl=(1) t.cpp
fn=(12) region()
20 13
cfn=(15) fib(int)
calls=1 -8
* 2563
cfn=(16) blockB(int)
calls=1 +30
+2 10535
fn=(15)
12 1000
cfn=(17) fib(int)'2
calls=5 *
* 1563
fn=(17)
12 1563
fn=(16)
50 10535
totals: 13111
)";

}  // namespace

TEST(CallgrindFormat, FragmentSelfInclusiveSharedPoolsRecursion) {
  auto parts = parse(kFragment);
  ASSERT_EQ(parts.size(), 1u);
  const cg::CostTable& t = parts[0].table;
  EXPECT_EQ(fn(t, "region()").self[0], 13u);
  EXPECT_EQ(fn(t, "fib(int)").self[0], 2563u);  // 1000 + 1563 of level '2, merged
  EXPECT_EQ(fn(t, "fib(int)").calls, 1u);
  EXPECT_EQ(fn(t, "fib(int)").recursive_calls, 5u);
  EXPECT_EQ(fn(t, "blockB(int)").self[0], 10535u);
  auto incl = t.inclusive();
  for (std::size_t i = 0; i < t.functions.size(); ++i) {
    if (t.functions[i].name == "region()") {
      EXPECT_EQ(incl[i][0], 13111u);  // 13 + 2563 + 10535
    }
    if (t.functions[i].name == "fib(int)") {
      EXPECT_EQ(incl[i][0], 2563u);  // not 2563 + 1563 again
    }
  }
  EXPECT_TRUE(parts[0].info.summary_wrapped);  // 2^64 - 20390, ignored in favour of totals
  EXPECT_EQ(parts[0].info.totals, cg::Costs{13111});
}

TEST(CallgrindFormat, SpecificationStyleFileWithoutTotalsAndUncompressedNames) {
  // In the style of the specification's own example: no creator, no totals:, long names.
  auto parts = parse("events: Instructions Flops\nfl=file1.c\nfn=main\n16 20 1\ncfn=func1\ncalls=1 50\n16 400\ncfl=file2.c\ncfn=func2\ncalls=3 20\n16 400\n\n"
                     "fl=file1.c\nfn=func1\n51 100\ncfl=file2.c\ncfn=func2\ncalls=2 20\n51 300\n\nfl=file2.c\nfn=func2\n20 700 7\n");
  ASSERT_EQ(parts.size(), 1u);
  const auto& t = parts[0].table;
  EXPECT_EQ(fn(t, "main").self, (cg::Costs{20, 1}));
  EXPECT_EQ(fn(t, "func2").self, (cg::Costs{700, 7}));
  EXPECT_EQ(fn(t, "func2").calls, 5u);
  EXPECT_EQ(fn(t, "func2").file, "file2.c");
}

TEST(CallgrindFormat, InstrPositionsHexRelativeAndMissingTrailingCosts) {
  auto parts = parse("creator: callgrind-3.19.0\npositions: instr line\nevents: Ir Dr Dw\nob=(1) /bin/x\nfl=(1) a.c\nfn=(1) f\n"
                     "0x4011a0 12 5 1\n+3 * 2\n-1 +1 4 0 9\nfi=(2) h.h\n+8 -4 100\nfe=(1)\n* * 1\ncfn=(2) g\ncalls=2 0x401000 3\n+4 1 70 7\n"
                     "fn=(2)\n0x401000 3 70 7\ntotals: 182 8 9\n");
  const auto& t = parts.at(0).table;
  EXPECT_EQ(fn(t, "f").self, (cg::Costs{112, 1, 9}));
  EXPECT_EQ(fn(t, "g").object, "/bin/x");
  EXPECT_EQ(fn(t, "g").calls, 2u);
}

TEST(CallgrindFormat, CombinedPartsAndHeaderOnlyPart) {
  std::string two = "version: 1\ncreator: callgrind-3.19.0\ncmd:  ./t\npart: 1\ndesc: Trigger: Client Request: block:A\npositions: line\nevents: Ir Dr\n"
                    "fn=(1) a\n1 10 2\ntotals: 10 2\n\npart: 2\ndesc: Trigger: Client Request: block:B\npositions: line\nevents: Ir Dr\n"
                    "fn=(2) b\n1 7\nfn=(1)\n1 1\ntotals: 8\n\npart: 3\ndesc: Trigger: Program termination\nevents: Ir Dr\nsummary: 0\ntotals: 0\n";
  auto parts = parse(two);
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0].info.trigger, "Client Request: block:A");
  EXPECT_EQ(parts[1].info.trigger, "Client Request: block:B");
  EXPECT_EQ(parts[1].info.cmd, "./t");
  EXPECT_EQ(fn(parts[1].table, "a").self, (cg::Costs{1, 0}));  // name ID 1 kept across parts
  EXPECT_TRUE(parts[2].table.empty());
  EXPECT_EQ(parts[2].info.part, 3);
}

TEST(CallgrindFormat, Undecorate) {
  EXPECT_EQ(cg::undecorate("fib(int)'2"), "fib(int)");
  EXPECT_EQ(cg::undecorate("B'A"), "B");
  EXPECT_EQ(cg::undecorate("C'B'A"), "C");
  EXPECT_EQ(cg::undecorate("f<(char)39>(x)'3"), "f<(char)39>(x)");
  EXPECT_EQ(cg::undecorate("std::operator<< <std::char_traits<char> >(std::ostream&, char const*)'2"),
            "std::operator<< <std::char_traits<char> >(std::ostream&, char const*)");
  EXPECT_EQ(cg::undecorate("(below main)"), "(below main)");
  EXPECT_EQ(cg::undecorate("g<'a'>()"), "g<'a'>()");
}

// ---- bad input ---------------------------------------------------------------------------------

TEST(CallgrindFormat, BadInputsNameTheLine) {
  struct Case {
    const char* what;
    std::string text;
    std::string expect;  // substring of the message
  } cases[] = {
      {"empty file", "", "t.out:0: found an empty file"},
      {"only comments", "# callgrind format\n\n", "only comments"},
      {"not callgrind", "hello world\nfoo bar\n", "t.out:1: found 'hello world' (not a callgrind file)"},
      {"json", "{\"format\": \"adequa.profile/1\"}\n", "not a callgrind file"},
      {"unknown spec", "creator: callgrind-3.19.0\nevents: Ir\nfn=(1) f\n1 2\nxyz=3\ntotals: 2\n", "t.out:5: found an unknown line type 'xyz='"},
      {"unknown header", "events: Ir\nbogus: 1\n", "t.out:2: found an unknown line type 'bogus'"},
      {"garbage line", "events: Ir\nfn=f\n1 2\n%%%\n", "t.out:4: found an unknown line type '%%%'"},
      {"cost before fn", "creator: callgrind-3.19.0\nevents: Ir\nfl=(1) a.c\n3 4\ntotals: 4\n", "t.out:4: found a cost line '3 4' before any fn="},
      {"too many columns", "events: Ir Dr\nfn=f\n1 2 3 4\n", "t.out:3: found more than 2 cost column(s)"},
      {"no events", "creator: callgrind-3.19.0\nfn=f\n1 2\n", "t.out:2: found 'fn', expected an 'events:' header"},
      {"truncated", "creator: callgrind-3.19.0\nevents: Ir\nfn=(1) f\n1 2\n", "the file looks truncated"},
      {"truncated header", "# callgrind format\nversion: 1\ncreator: callgrind-3.19.0\npid: 3\n", "an 'events:' line"},
      {"truncated after calls", "creator: callgrind-3.19.0\nevents: Ir\nfn=(1) f\ncfn=(2) g\ncalls=1 4\n", "t.out:5: found the end of the file, expected the call cost line"},
      {"totals mismatch", "events: Ir\nfn=f\n1 2\ntotals: 3\n", "t.out:4: found totals Ir = 3"},
      {"undefined id", "events: Ir\nfn=(7)\n1 2\n", "t.out:2: found fn=(7) used before its definition"},
      {"bad number", "events: Ir\nfn=f\n1 2x\n", "t.out:3: found '1 2x'"},
      {"negative cost", "events: Ir\nfn=f\n1 -2\n", "t.out:3"},
      {"calls without cfn", "events: Ir\nfn=f\ncalls=1 2\n1 2\n", "t.out:3: found calls= without a preceding cfn="},
      {"version 2", "version: 2\nevents: Ir\n", "t.out:1: found format version 2"},
      {"second events", "events: Ir\nevents: Dr\n", "t.out:2: found a second 'events:' line"},
  };
  for (const auto& c : cases) {
    std::string msg = error_of(c.text);
    EXPECT_NE(msg.find(c.expect), std::string::npos) << c.what << ": got '" << msg << "'";
  }
}

TEST(CallgrindFormat, FileReaderMatchesTextReaderAcrossChunkBoundaries) {
  // A file larger than one read chunk, so lines straddle chunk boundaries.
  fs::path f = adequa::callgrind::testing::work_dir() / "chunks.out";
  std::string s = "creator: callgrind-3.19.0\npositions: line\nevents: Ir Dr\n";
  std::uint64_t ir = 0, dr = 0;
  for (int k = 0; k < 500000; ++k) {
    if (k % 2500 == 0) s += "fn=(" + std::to_string(k / 2500) + ") function_number_" + std::to_string(k / 2500) + "\n";
    s += "+1 " + std::to_string(100000 + k % 97) + " " + std::to_string(k % 5) + "\n";
    ir += std::uint64_t(100000 + k % 97);
    dr += std::uint64_t(k % 5);
  }
  s += "totals: " + std::to_string(ir) + " " + std::to_string(dr) + "\n";
  std::ofstream(f) << s;
  ASSERT_GT(fs::file_size(f), 4u << 20);
  std::vector<cg::Part> parts;
  cg::parse_file(f, [&](cg::Part&& p) { parts.push_back(std::move(p)); });
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].table.functions.size(), 200u);
  EXPECT_EQ(parts[0].table.self_total(), (cg::Costs{ir, dr}));
  // Truncating the file in the middle is reported.
  std::ofstream(f) << s.substr(0, s.size() / 2);
  EXPECT_THROW(cg::parse_file(f, [](cg::Part&&) {}), adequa::InputError);
}

TEST(CallgrindFormat, WriterRoundTrips) {
  auto parts = parse(kFragment);
  std::string text = cg::to_callgrind_text(parts[0].table, "./t", "all");
  auto back = parse(text);
  ASSERT_EQ(back.size(), 1u);
  const auto& a = parts[0].table;
  const auto& b = back[0].table;
  EXPECT_EQ(b.self_total(), a.self_total());
  for (const auto& f : a.functions) {
    EXPECT_EQ(fn(b, f.name).self, f.self) << f.name;
    EXPECT_EQ(fn(b, f.name).calls, f.calls) << f.name;
  }
  auto ia = a.inclusive(), ib = b.inclusive();
  for (std::size_t i = 0; i < a.functions.size(); ++i)
    for (std::size_t j = 0; j < b.functions.size(); ++j)
      if (a.functions[i].name == b.functions[j].name) {
        EXPECT_EQ(ia[i], ib[j]) << a.functions[i].name;
      }
}
