// The command as a user meets it: exit codes, messages, files written or not.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <sstream>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;

namespace {

struct Result {
  int code;
  std::string out, err;
};

fs::path tmp_root() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("adequa_cli_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

Result run_adequa(const std::string& args) {
  fs::path out = tmp_root() / "stdout.txt", err = tmp_root() / "stderr.txt";
  // "__interrupt__ DIR ARGS": SIGINT, as a user's Ctrl-C would, once DIR/records.csv exists
  // (the first run is complete), so the test does not depend on the machine's speed.
  std::string a = args, cmd;
  if (a.rfind("__interrupt__ ", 0) == 0) {
    a = a.substr(14);
    std::string dir = a.substr(0, a.find(' '));
    a = a.substr(dir.size() + 1);
    cmd = "bash -c '" + std::string(ADEQUA_BINARY) + " " + a + " >" + out.string() + " 2>" + err.string() +
          " & pid=$!; for i in $(seq 1 1200); do [ -f " + dir + "/records.csv ] && break; sleep 0.05; done; kill -INT $pid; wait $pid'";
  } else {
    cmd = std::string(ADEQUA_BINARY) + " " + a + " >" + out.string() + " 2>" + err.string();
  }
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

fs::path write(const std::string& name, const std::string& content) {
  fs::path p = tmp_root() / name;
  std::ofstream(p) << content;
  return p;
}

std::string graph_text() {
  return R"({"format": "adequa.graph/1", "blocks": [
    {"id": "A", "kinds": ["cpu"]}, {"id": "B", "kinds": ["cpu"]}],
    "edges": [{"from": "A", "to": "B", "bytes": 64}]})";
}

}  // namespace

TEST(Cli, HelpListsTheSubcommands) {
  Result r = run_adequa("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* s : {"graph", "run"}) EXPECT_NE(r.out.find(s), std::string::npos) << s;
  EXPECT_EQ(run_adequa("run --help").code, 0);
  EXPECT_EQ(run_adequa("graph synth --help").code, 0);
}

TEST(Cli, GraphSynthValidateDotRoundTrip) {
  fs::path g = tmp_root() / "g.json";
  ASSERT_EQ(run_adequa("graph synth --blocks 7 --seed 2 --out " + g.string()).code, 0);
  Result v = run_adequa("graph validate " + g.string() + " --json");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(json::parse(v.out)["blocks"], 7);
  Result same = run_adequa("graph synth --blocks 7 --seed 2");
  EXPECT_EQ(same.out, adequa::read_text_file(g));  // deterministic, and stdout by default
  fs::path m = write("m.json", R"({"format": "adequa.mapping/1", "assignment": {"B0": "cpu0", "B1": "pool0"}})");
  Result dot = run_adequa("graph dot " + g.string() + " --mapping " + m.string());
  EXPECT_EQ(dot.code, 0) << dot.err;
  EXPECT_NE(dot.out.find("@pool0"), std::string::npos);
}

TEST(Cli, RunWritesResultsAndJson) {
  fs::path g = tmp_root() / "g4.json", out = tmp_root() / "run4";
  ASSERT_EQ(run_adequa("graph synth --blocks 4 --seed 5 --max-mflop 0.1 --max-stream-mib 0.1 --out " + g.string()).code, 0);
  Result r = run_adequa("run --graph " + g.string() + " --mode multicore --runs 2 --frames 5 --json --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  json s = json::parse(r.out);
  EXPECT_EQ(s["runs_complete"], 2);
  EXPECT_EQ(s["assignment"]["B0"], "pool0");
  for (const char* f : {"records.csv", "summary.json", "trace.json", "profile.json"}) EXPECT_TRUE(fs::exists(out / f)) << f;
  Result a = run_adequa("run --graph " + g.string() + " --mode cpu --model async --depth 3 --frames 5 --quiet --out " + (tmp_root() / "run4a").string());
  EXPECT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.out.find("async model"), std::string::npos);
}

// Bad input: exit 2, one message naming file/key, nothing written.
struct BadCase {
  std::string name, args, message;
};

TEST(Cli, BadInputExitsTwoWithAClearMessageAndWritesNothing) {
  fs::path good = write("good.json", graph_text());
  fs::path invalid = write("invalid.json", "{\"format\": \"adequa.graph/1\",\n \"blocks\": [\n");
  fs::path wrongfmt = write("wrongfmt.json", R"({"format": "adequa.profile/1", "blocks": [], "edges": []})");
  fs::path missing = write("missing.json", R"({"format": "adequa.graph/1", "blocks": []})");
  fs::path cyclic = write("cyclic.json", R"({"format": "adequa.graph/1", "blocks": [
    {"id": "A", "kinds": ["cpu"]}, {"id": "B", "kinds": ["cpu"]}],
    "edges": [{"from": "A", "to": "B", "bytes": 1}, {"from": "B", "to": "A", "bytes": 1}]})");
  fs::path unknown_map = write("unknown_map.json", R"({"format": "adequa.mapping/1", "assignment": {"A": "cpu0", "B": "cpu0", "Q": "cpu0"}})");
  fs::path kind_map = write("kind_map.json", R"({"format": "adequa.mapping/1", "assignment": {"A": "pool0", "B": "cpu0"}})");
  fs::path afile = write("plainfile", "x");
  fs::path out = tmp_root() / "never";
  std::vector<BadCase> cases = {
      {"invalid JSON", "graph validate " + invalid.string(), "invalid.json:3: found invalid JSON"},
      {"wrong format", "graph validate " + wrongfmt.string(), "format: found string \"adequa.profile/1\", expected \"adequa.graph/1\""},
      {"missing key", "graph validate " + missing.string(), "missing.json: edges: found no such key"},
      {"cyclic graph", "graph validate " + cyclic.string(), "a cycle A -> B -> A"},
      {"no such file", "graph validate " + (tmp_root() / "nope.json").string(), "nope.json: found no such file"},
      {"unknown block in mapping", "run --graph " + good.string() + " --mapping " + unknown_map.string() + " --out " + out.string(),
       "assignment.Q: found unknown block \"Q\""},
      {"kind without implementation", "run --graph " + good.string() + " --mapping " + kind_map.string() + " --out " + out.string(),
       "unit \"pool0\" of kind cpu_pool, which block A has no implementation for"},
      {"missing dataset", "run --algorithm synth --dataset " + (tmp_root() / "nodata").string() + " --mode cpu --out " + out.string(),
       "nodata: found no such file or folder"},
      {"non-writable out", "run --graph " + good.string() + " --mode cpu --out " + (afile / "sub").string(), "plainfile/sub: found cannot create directory"},
      {"no mode nor mapping", "run --graph " + good.string() + " --out " + out.string(), "neither --mapping nor --mode"},
      {"unknown algorithm", "run --algorithm nosuch --mode cpu --out " + out.string(), "--algorithm: found \"nosuch\", expected one of:"},
      {"bad frames", "run --graph " + good.string() + " --mode cpu --frames 0 --out " + out.string(), "--frames: found 0, expected at least 1 frame"},
      {"unknown flag", "run --bogus", "bogus"},
  };
  for (const auto& c : cases) {
    Result r = run_adequa(c.args);
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.name;
  }
}

TEST(Cli, SigintKeepsCompletedRunsAndResumeFinishesThem) {
  fs::path g = tmp_root() / "gi.json", out = tmp_root() / "interrupted";
  ASSERT_EQ(run_adequa("graph synth --blocks 4 --seed 9 --max-mflop 8 --max-stream-mib 1 --out " + g.string()).code, 0);
  std::string args = "run --graph " + g.string() + " --mode cpu --runs 60 --frames 10 --quiet --out " + out.string();
  Result r = run_adequa("__interrupt__ " + out.string() + " " + args);
  ASSERT_EQ(r.code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos);
  json s = json::parse(adequa::read_text_file(out / "summary.json"));  // complete JSON, never truncated
  ASSERT_TRUE(s["interrupted"].get<bool>());
  int complete = s["runs_complete"];
  ASSERT_GE(complete, 1);
  ASSERT_LT(complete, 60);
  // The signal lands inside a run (that run is "partial", its rows in records.partial.csv) or,
  // rarely, between two runs (no partial run at all).
  if (s["runs"].back()["status"] == "partial") {
    EXPECT_TRUE(fs::exists(out / "records.partial.csv"));
    EXPECT_EQ(int(s["runs"].size()), complete + 1);
  } else {
    EXPECT_EQ(int(s["runs"].size()), complete);
  }
  json t = json::parse(adequa::read_text_file(out / "trace.json"));
  EXPECT_FALSE(t["traceEvents"].empty());

  Result resumed = run_adequa(args + " --resume --json");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  json s2 = json::parse(resumed.out);
  EXPECT_EQ(s2["runs_complete"], 60);
  EXPECT_EQ(s2["resumed_from_run"], complete);
  EXPECT_FALSE(s2["interrupted"].get<bool>());
  EXPECT_EQ(s2["stats"]["blocks"]["B0"]["time_ms"]["n"], 600);
  EXPECT_FALSE(fs::exists(out / "records.partial.csv"));
  std::string rec = adequa::read_text_file(out / "records.csv");
  EXPECT_EQ(std::count(rec.begin(), rec.end(), '\n'), 1 + 60 * 10 * 4);
  // Resuming with different settings is refused, naming the input.
  Result bad = run_adequa("run --graph " + g.string() + " --mode cpu --runs 60 --frames 11 --quiet --resume --out " + out.string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--resume: --frames differs from the run being resumed (11 now, 10 in " + (out / "manifest.json").string() + ")"),
            std::string::npos)
      << bad.err;
}

TEST(Cli, SameInputSameOutputsAcrossRepeatedRuns) {
  fs::path g = tmp_root() / "gd.json";
  ASSERT_EQ(run_adequa("graph synth --blocks 6 --seed 4 --max-mflop 0.2 --out " + g.string()).code, 0);
  std::vector<json> sums;
  std::vector<std::string> shapes;
  for (const char* mode : {"cpu", "multicore", "cpu"}) {
    fs::path out = tmp_root() / (std::string("det_") + mode + std::to_string(sums.size()));
    Result r = run_adequa("run --graph " + g.string() + " --mode " + mode + " --runs 2 --frames 6 --json --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    sums.push_back(json::parse(r.out));
    // records.csv without its timing columns
    std::istringstream in(adequa::read_text_file(out / "records.csv"));
    std::string line, shape;
    while (std::getline(in, line)) {
      std::vector<std::string> c;
      std::string cell;
      std::istringstream ls(line);
      while (std::getline(ls, cell, ',')) c.push_back(cell);
      shape += c[0] + "," + c[1] + "," + c[2] + "\n";
    }
    shapes.push_back(shape);
  }
  EXPECT_EQ(sums[0]["output_checksum"], sums[1]["output_checksum"]);
  EXPECT_EQ(sums[0]["output_checksum"], sums[2]["output_checksum"]);
  EXPECT_EQ(shapes[0], shapes[2]);
  EXPECT_EQ(shapes[0], shapes[1]);
}

// Issue 23 item 6: a dataset is measured whole unless --frames says otherwise (and the command says
// how many), and `graph show --algorithm hoofr` needs no dataset.
TEST(Cli, RunMeasuresTheWholeDatasetAndGraphShowNeedsNoDataset) {
  const std::string pano = std::string(ADEQUA_SOURCE_DIR) + "/tests/bad_inputs/files/ok_pano";
  fs::path out = tmp_root() / "whole";
  Result r = run_adequa("run --algorithm ratslam --dataset " + pano + " --mode cpu --quiet --no-trace --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("measured every frame of the dataset: 2 frames a run"), std::string::npos) << r.out;
  EXPECT_EQ(json::parse(adequa::read_text_file(out / "summary.json"))["frames"], 2);
  Result more = run_adequa("run --algorithm ratslam --dataset " + pano + " --frames 3 --mode cpu --quiet --out " + (tmp_root() / "more").string());
  EXPECT_EQ(more.code, 2);
  EXPECT_NE(more.err.find("--frames: found 3 frames, expected at most the 2 frames the dataset holds"), std::string::npos) << more.err;
  for (const char* alg : {"hoofr", "ratslam"}) {
    Result g = run_adequa(std::string("graph show --algorithm ") + alg);
    EXPECT_EQ(g.code, 0) << alg << ": " << g.err;
    EXPECT_NE(g.out.find("graph "), std::string::npos) << g.out;
    Result j = run_adequa(std::string("graph show --json --algorithm ") + alg);
    ASSERT_EQ(j.code, 0) << alg << ": " << j.err;
    EXPECT_GE(json::parse(j.out)["blocks"].size(), 4u) << alg;
  }
}

// Issue 23 item 5: an interrupt during `graph synth` ends it (exit 130) instead of being ignored.
TEST(Cli, SigintStopsALargeGraphSynth) {
  fs::path g = tmp_root() / "big.json";
  std::string cmd = "bash -c '" + std::string(ADEQUA_BINARY) + " graph synth --blocks 100000 --out " + g.string() +
                    " 2>/dev/null & pid=$!; sleep 1; kill -INT $pid; wait $pid'";
  const auto t0 = std::chrono::steady_clock::now();
  int rc = std::system(cmd.c_str());
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, 130);
  EXPECT_LT(s, 10.0) << "the interrupt was honoured late";
  EXPECT_FALSE(fs::exists(g));
}
