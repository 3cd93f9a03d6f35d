// `adequa partition` end to end on the paper's scenarios: output format, determinism of the
// mapping file, traces, `--solver all`, STG import, and exit code 2 with a precise message.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;

namespace {

struct CliRun {
  int rc;
  std::string out, err;
};

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("adequa-partition-test-" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

#ifndef ADEQUA_BINARY
#define ADEQUA_BINARY ""  // link.txt without "adequa": the tests below skip
#endif

CliRun run(const std::string& args) {
  if (std::string(ADEQUA_BINARY).empty()) return {-1, "", "adequa binary not built with this test"};
  fs::path d = temp_dir();
  std::string cmd = std::string("cd ") + ADEQUA_SOURCE_DIR + " && " + ADEQUA_BINARY + " partition " + args + " >" + (d / "out.txt").string() +
                    " 2>" + (d / "err.txt").string();
  int st = std::system(cmd.c_str());
  CliRun r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, adequa::read_text_file(d / "out.txt"), adequa::read_text_file(d / "err.txt")};
  return r;
}

const std::string kRatLaptop =
    "--graph profiles/paper/ratslam.graph.json --profile profiles/paper/ratslam-laptop.profile.json "
    "--platform scenarios/paper-laptop-i7-mx110.json";

}  // namespace

TEST(PartitionCli, PaperRatslamLaptopMincutJson) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  CliRun r = run(kRatLaptop + " --model sync --objective latency --solver mincut --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = adequa::json::parse(r.out);
  EXPECT_EQ(j["format"], "adequa.mapping/1");
  EXPECT_EQ(j["solver"], "mincut");
  EXPECT_EQ(j["objective"], "latency");
  EXPECT_TRUE(j["optimal"].get<bool>());
  EXPECT_EQ(j["assignment"]["Camera"], "cpu0");
  EXPECT_EQ(j["assignment"]["FB4"], "gpu0");  // 84.81 ms on the MX110 against 133.93 on the CPU
  EXPECT_EQ(j["schedule"].size(), 7u);
  for (const char* k : {"split", "transfers", "inputs", "objective_value"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["inputs"]["graph"]["hash"], adequa::file_hash(fs::path(ADEQUA_SOURCE_DIR) / "profiles/paper/ratslam.graph.json"));
  // Below the paper's all-GPU total of 139.36 ms: FB1 split between the pool and the GPU.
  EXPECT_LT(j["objective_value"].get<double>(), 139.36);
}

TEST(PartitionCli, MappingFileIsByteIdenticalAcrossRuns) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  for (const char* solver : {"mincut", "anneal"}) {
    std::string a = (d / "a.json").string(), b = (d / "b.json").string();
    ASSERT_EQ(run(kRatLaptop + " --solver " + solver + " --out " + a).rc, 0);
    ASSERT_EQ(run(kRatLaptop + " --solver " + solver + " --out " + b).rc, 0);
    EXPECT_EQ(adequa::read_text_file(a), adequa::read_text_file(b)) << solver;
  }
  std::string a = (d / "c.json").string(), b = (d / "d.json").string();
  std::string hoofr = "--graph profiles/paper/hoofr.graph.json --profile profiles/paper/hoofr-laptop.profile.json "
                      "--platform scenarios/paper-laptop-i7-mx110.json --model async --solver bnb";
  ASSERT_EQ(run(hoofr + " --out " + a).rc, 0);
  ASSERT_EQ(run(hoofr + " --out " + b).rc, 0);
  EXPECT_EQ(adequa::read_text_file(a), adequa::read_text_file(b));
}

TEST(PartitionCli, TraceAllSolversAndEvaluate) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  std::string trace = (d / "trace.json").string();
  CliRun r = run("--graph profiles/paper/hoofr.graph.json --profile profiles/paper/hoofr-tx1.profile.json "
              "--platform scenarios/paper-jetson-tx1.json --model async --solver all --trace " + trace);
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* s : {"exhaustive", "milp", "bnb", "heft", "peft", "anneal"}) EXPECT_NE(r.out.find("| " + std::string(s)), std::string::npos) << s;
  EXPECT_NE(r.out.find("skipped"), std::string::npos);  // mincut does not apply to async
  auto t = adequa::load_json_file(trace);
  EXPECT_GT(t["traceEvents"].size(), 6u);
  CliRun e = run(kRatLaptop + " --evaluate profiles/paper/ratslam-paper.mapping.json --no-split");
  ASSERT_EQ(e.rc, 0) << e.err;
  EXPECT_NE(e.out.find("FB1"), std::string::npos);
  EXPECT_NE(e.out.find("predicted: latency 139."), std::string::npos) << e.out;
}

TEST(PartitionCli, StgImport) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  fs::path d = temp_dir();
  std::ofstream(d / "tiny.stg") << "3\n 0 0 0\n 1 4 1 0\n 2 3 1 0\n 3 5 2 1 2\n 4 0 1 3\n# comment\n";
  CliRun r = run("--stg " + (d / "tiny.stg").string() + " --cores 2 --model async --solver bnb --json");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = adequa::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["objective_value"].get<double>(), 9.0);
  EXPECT_TRUE(j["optimal"].get<bool>());
}

TEST(PartitionCli, BadInputExitsTwoWithTheKey) {
  if (std::string(ADEQUA_BINARY).empty()) GTEST_SKIP() << "adequa not linked (tests/partitioner/link.txt)";
  CliRun r = run("--graph profiles/paper/ratslam.graph.json --profile profiles/paper/hoofr-laptop.profile.json "
              "--platform scenarios/paper-laptop-i7-mx110.json");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("no entry for block \"FB1\""), std::string::npos) << r.err;
  r = run(kRatLaptop + " --solver exhaustive --deadline-ms 10");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--deadline-ms"), std::string::npos) << r.err;
  r = run(kRatLaptop + " --pin FB1=tpu0");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--pin FB1=tpu0"), std::string::npos) << r.err;
  r = run("--graph profiles/paper/hoofr.graph.json --profile profiles/paper/hoofr-tx1.profile.json "
          "--platform scenarios/paper-jetson-tx1.json --pin Extraction=cpu0");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cpu0"), std::string::npos) << r.err;
  r = run(kRatLaptop + " --solver milp");
  EXPECT_EQ(r.rc, 2);  // sync model
  EXPECT_NE(r.err.find("--solver milp"), std::string::npos) << r.err;
}
