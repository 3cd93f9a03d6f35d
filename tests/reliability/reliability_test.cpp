// Reliability of the command as a whole: SIGINT/SIGTERM during a long `partition`, `run` or `profile` leaves
// complete files only (the best mapping so far marked "interrupted", or nothing), and the same
// input and seed give byte-identical outputs, timings aside (issue 10, items 5 and 6).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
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
    fs::path p = fs::temp_directory_path() / ("adequa_rel_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// A sanitizer build of adequa (scripts/test --sanitize) cannot run under valgrind: both take over
// the address space.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define ADEQUA_REL_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ADEQUA_REL_SANITIZED 1
#endif
#ifdef ADEQUA_REL_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

// Runs `adequa ARGS`; with a signal, sends it once the command catches it and `wait_for` exists
// and `after_s` more seconds have passed (or after `delay_s` when wait_for is empty), as a user's
// Ctrl-C or a batch system's SIGTERM would.
Result run_adequa(const std::string& args, const char* signal = nullptr, const fs::path& wait_for = {}, double delay_s = 1.0,
                  double after_s = 0) {
  fs::path out = tmp_root() / "stdout.txt", err = tmp_root() / "stderr.txt";
  std::string base = std::string(ADEQUA_BINARY) + " " + args + " >" + q(out) + " 2>" + q(err);
  std::string cmd;
  if (signal) {
    std::string wait = wait_for.empty() ? "sleep " + std::to_string(delay_s)
                                        : "for i in \\$(seq 1 2400); do [ -e " + q(wait_for) + " ] && break; sleep 0.05; done" +
                                              (after_s > 0 ? "; sleep " + std::to_string(after_s) : std::string());
    // A background job of a non-interactive shell starts with SIGINT ignored, and a signal that
    // arrives before the command installs its handler is lost (SIGINT) or kills it (SIGTERM): on a
    // loaded machine start-up can take longer than delay_s. So first wait (at most 60 s) until
    // /proc says the signal is caught.
    const std::string bit = std::string(signal) == "INT" ? "2" : std::string(signal) == "TERM" ? "16384" : "";
    const std::string caught = bit.empty() ? std::string()
                                           : "for i in \\$(seq 1 1200); do [ -e /proc/\\$pid ] || break; m=\\$(awk '/^SigCgt/{print \\$2}' /proc/\\$pid/status "
                                             "2>/dev/null); [ -n \\\"\\$m\\\" ] && (( 0x\\$m & " +
                                                 bit + " )) && break; sleep 0.05; done; ";
    cmd = "bash -c \"" + base + " & pid=\\$!; " + caught + wait + "; kill -" + signal + " \\$pid; wait \\$pid\"";
  } else {
    cmd = base;
  }
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

// A random layered STG of n tasks (plus the dummy entry and exit), deterministic in `seed`.
fs::path write_stg(const std::string& name, int n, std::uint32_t seed) {
  std::uint64_t s = seed;
  auto next = [&] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return std::uint32_t(s >> 33);
  };
  std::ostringstream o;
  o << n << "\n0 0 0\n";
  for (int i = 1; i <= n; ++i) {
    int k = 1 + int(next() % std::min(3, i));
    std::vector<int> preds;
    for (int j = 0; j < k; ++j) {
      int p = int(next() % i);
      if (std::find(preds.begin(), preds.end(), p) == preds.end()) preds.push_back(p);
    }
    o << i << " " << 1 + next() % 30 << " " << preds.size();
    for (int p : preds) o << " " << p;
    o << "\n";
  }
  o << n + 1 << " 0 1 " << n << "\n";
  fs::path p = tmp_root() / name;
  std::ofstream(p) << o.str();
  return p;
}

// An interrupted partition either wrote nothing or a complete mapping marked interrupted that
// `partition --evaluate` accepts.
// The sync model's objective is a function of the assignment, so --evaluate must reproduce it; the
// async one also depends on the order the search found, which --evaluate does not replay.
void expect_interrupted_mapping(const Result& r, const fs::path& out, const std::string& stg_args, bool must_exist) {
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  for (const auto& e : fs::directory_iterator(out.parent_path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary file left: " << e.path();
  if (!fs::exists(out)) {
    EXPECT_FALSE(must_exist) << "no mapping written, but the solver starts from a heuristic mapping";
    return;
  }
  json m = json::parse(adequa::read_text_file(out));  // complete JSON, never truncated
  EXPECT_EQ(m["format"], "adequa.mapping/1");
  EXPECT_TRUE(m.value("interrupted", false));
  EXPECT_EQ(m["search"]["termination"], "interrupted") << m["search"].dump();
  Result ev = run_adequa(stg_args + " --evaluate " + q(out) + " --json");
  ASSERT_EQ(ev.code, 0) << ev.err;
  if (m["model"] == "sync") {
    EXPECT_NEAR(json::parse(ev.out)["objective_value"].get<double>(), m["objective_value"].get<double>(), 1e-9);
  }
}

}  // namespace

// Exhaustive search over assignments and orders of 20 blocks on 4 cores does not end for hours:
// SIGINT after a second stops it.
TEST(Interruption, SigintDuringExhaustivePartitionWritesNothingOrAMarkedCompleteMapping) {
  fs::path stg = write_stg("big.stg", 18, 3), out = tmp_root() / "exh" / "mapping.json";
  fs::create_directories(out.parent_path());
  std::string args = "partition --stg " + q(stg) + " --cores 4 --model async";
  Result r = run_adequa(args + " --solver exhaustive --time-limit-s 3000 --out " + q(out), "INT");
  expect_interrupted_mapping(r, out, args, false);
}

// Branch and bound and annealing start from the HEFT/PEFT mapping, so an interrupted search
// always has a best-so-far: it must be written, whole and marked.
TEST(Interruption, SigtermDuringBranchAndBoundKeepsTheBestMappingMarked) {
  // An instance bnb cannot prove within 2 s (with the bounds for identical units most random STG
  // instances are proven at once): the first of a few seeds whose 2 s run ends unproven.
  fs::path out = tmp_root() / "bnb" / "mapping.json", stg;
  fs::create_directories(out.parent_path());
  std::string args;
  for (std::uint32_t seed = 5; seed < 25 && stg.empty(); ++seed) {
    const fs::path f = write_stg("hard" + std::to_string(seed) + ".stg", 60, seed);
    const std::string a = "partition --stg " + q(f) + " --cores 3 --model async";
    const Result probe = run_adequa(a + " --solver bnb --time-limit-s 2 --json");
    if (probe.code == 0 && !json::parse(probe.out).value("optimal", true)) {
      stg = f;
      args = a;
    }
  }
  ASSERT_FALSE(stg.empty()) << "every probed instance was proven within 2 s";
  Result r = run_adequa(args + " --solver bnb --time-limit-s 3000 --out " + q(out), "TERM");
  expect_interrupted_mapping(r, out, args, true);
}

TEST(Interruption, SigintDuringAnnealKeepsTheBestMappingMarked) {
  fs::path stg = write_stg("big30.stg", 30, 7), out = tmp_root() / "anneal" / "mapping.json";
  fs::create_directories(out.parent_path());
  std::string args = "partition --stg " + q(stg) + " --cores 4 --model sync";
  Result r = run_adequa(args + " --solver anneal --iterations 2000000000 --out " + q(out), "INT");
  expect_interrupted_mapping(r, out, args, true);
  if (fs::exists(out)) {
    json m = json::parse(adequa::read_text_file(out));
    EXPECT_NE(m["search"]["message"].get<std::string>().find("(interrupted)"), std::string::npos);
  }
}

// `--solver all` stops at the interrupted solver and does not start the next ones.
TEST(Interruption, SigtermDuringSolverAllStopsAndMarks) {
  fs::path stg = write_stg("big_all.stg", 18, 11), out = tmp_root() / "all" / "mapping.json";
  fs::create_directories(out.parent_path());
  std::string args = "partition --stg " + q(stg) + " --cores 4 --model async";
  Result r = run_adequa(args + " --solver all --time-limit-s 3000 --json --out " + q(out), "TERM");
  expect_interrupted_mapping(r, out, args, false);
  json j = json::parse(r.out);  // the comparison printed so far is complete JSON too
  EXPECT_TRUE(j.value("interrupted", false));
  EXPECT_LT(j["rows"].size(), 7u);
}

// SIGTERM (the existing Cli test covers SIGINT) during `run`: every JSON in the output folder is
// complete, the interrupted run is partial, and --resume finishes.
TEST(Interruption, SigtermDuringRunLeavesCompleteFilesAndResumes) {
  fs::path g = tmp_root() / "g.json", out = tmp_root() / "run_term";
  ASSERT_EQ(run_adequa("graph synth --blocks 4 --seed 9 --max-mflop 8 --max-stream-mib 1 --out " + q(g)).code, 0);
  std::string args = "run --graph " + q(g) + " --mode cpu --runs 40 --frames 10 --quiet --out " + q(out);
  Result r = run_adequa(args, "TERM", out / "records.csv");
  ASSERT_EQ(r.code, 130) << r.err;
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
    if (e.path().extension() == ".json") {
      EXPECT_TRUE(json::accept(adequa::read_text_file(e.path()))) << "truncated or invalid: " << e.path();
    }
  }
  json s = json::parse(adequa::read_text_file(out / "summary.json"));
  EXPECT_TRUE(s["interrupted"].get<bool>());
  int complete = s["runs_complete"];
  EXPECT_GE(complete, 1);
  for (int i = 0; i < complete; ++i) EXPECT_EQ(s["runs"][i]["status"], "complete");
  Result resumed = run_adequa(args + " --resume --json");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(json::parse(resumed.out)["runs_complete"], 40);
}

// `profile` (issue 10 item 5): SIGINT to adequa while the run under callgrind is going is
// forwarded to that run, which stops between frames; the raw file is kept as
// callgrind.out.partial, status.json says partial, no profile.json is written, every JSON left is
// whole; `--resume` then profiles again (a partial callgrind run cannot be continued) and a
// second `--resume` keeps the complete profile.
TEST(Interruption, SigintDuringProfileMarksPartialAndResumeProfilesAgain) {
  if (kSanitized) GTEST_SKIP() << "valgrind cannot run an AddressSanitizer/ThreadSanitizer build of adequa";
  if (std::system("valgrind --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "needs valgrind";
  fs::path g = tmp_root() / "gp.json", out = tmp_root() / "prof_int";
  ASSERT_EQ(run_adequa("graph synth --blocks 3 --seed 2 --max-mflop 1 --max-stream-mib 0.2 --out " + q(g)).code, 0);
  // About 0.25 s a frame under callgrind here: 1000 frames outlast the signal, sent 20 s after
  // valgrind started (its log appears at once; the run's own files only at its end).
  std::string args = "profile --graph " + q(g) + " --frames 1000 --out " + q(out);
  Result r = run_adequa(args, "INT", out / "valgrind.log", 0, 20);
  if (r.err.find("valgrind cannot run") != std::string::npos) GTEST_SKIP() << "valgrind cannot run this adequa: " << r.err;
  ASSERT_EQ(r.code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "profile.json"));
  EXPECT_FALSE(fs::exists(out / "callgrind.out"));
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
    if (e.path().extension() == ".json") {
      EXPECT_TRUE(json::accept(adequa::read_text_file(e.path()))) << "truncated or invalid: " << e.path();
    }
  }
  EXPECT_EQ(json::parse(adequa::read_text_file(out / "status.json"))["status"], "partial");
  // The interrupted run inside (once it had started: the signal may land while valgrind still
  // loads it) keeps its own records, marked interrupted, with callgrind's collection beside them.
  if (fs::exists(out / "run" / "summary.json")) {
    EXPECT_TRUE(json::parse(adequa::read_text_file(out / "run" / "summary.json"))["interrupted"].get<bool>());
    EXPECT_TRUE(fs::exists(out / "callgrind.out.partial"));
  }

  std::string quick = "profile --graph " + q(g) + " --frames 3 --out " + q(out);
  Result again = run_adequa(quick + " --resume");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(again.err.find("kept"), std::string::npos) << "a partial profile must not be reused: " << again.err;
  EXPECT_EQ(json::parse(adequa::read_text_file(out / "status.json"))["status"], "complete");
  ASSERT_TRUE(fs::exists(out / "profile.json"));
  EXPECT_FALSE(fs::exists(out / "callgrind.out.partial"));
  Result kept = run_adequa(quick + " --resume");
  ASSERT_EQ(kept.code, 0) << kept.err;
  EXPECT_NE(kept.err.find("kept"), std::string::npos) << kept.err;
}

// Issue 23: SIGKILL of `adequa profile` left the program under valgrind running. It now runs in its
// own process group with PR_SET_PDEATHSIG: once adequa is killed, the child is dead within a second
// (gone, or a zombie waiting for its new parent to reap it).
TEST(Interruption, SigkillOfProfileTakesTheValgrindChildWithIt) {
  if (kSanitized) GTEST_SKIP() << "valgrind cannot run an AddressSanitizer/ThreadSanitizer build of adequa";
  if (std::system("valgrind --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "needs valgrind";
  fs::path g = tmp_root() / "gk.json", out = tmp_root() / "prof_kill", pidfile = tmp_root() / "child.pid";
  ASSERT_EQ(run_adequa("graph synth --blocks 3 --seed 2 --max-mflop 1 --max-stream-mib 0.2 --out " + q(g)).code, 0);
  const std::string cmd = "bash -c \"" + std::string(ADEQUA_BINARY) + " profile --graph " + q(g) + " --frames 1000 --out " + q(out) +
                          " >/dev/null 2>&1 & pid=\\$!; for i in \\$(seq 1 1200); do c=\\$(pgrep -P \\$pid | head -n 1); [ -n \\\"\\$c\\\" ] && break; sleep 0.05; done; "
                          "sleep 1; echo \\$c > " + q(pidfile) + "; kill -KILL \\$pid; wait \\$pid; sleep 1\"";
  const int rc = std::system(cmd.c_str());
  (void)rc;  // adequa's own status is the SIGKILL
  std::string child = adequa::read_text_file(pidfile);
  while (!child.empty() && (child.back() == '\n' || child.back() == ' ')) child.pop_back();
  ASSERT_FALSE(child.empty()) << "no child under valgrind was seen";
  std::ifstream stat("/proc/" + child + "/stat");
  std::string pid_s, comm, state;
  if (stat >> pid_s >> comm >> state) {
    EXPECT_EQ(state, "Z") << "the child " << child << " (" << comm << ") still runs after adequa was killed";
  }
}

namespace {

// A JSON value with everything that measures time (or names the machine) taken out.
json without_timings(const json& j) {
  if (j.is_object()) {
    json o = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      bool timing = k == "created" || k == "machine" || k == "stats" || k == "units" || k == "time_s" || k == "wall_s" ||
                    k.ends_with("_ms") || k.ends_with("_ns") || k.ends_with("_s") || k == "time_ms";
      if (!timing) o[k] = without_timings(it.value());
    }
    return o;
  }
  if (j.is_array()) {
    json a = json::array();
    for (const auto& v : j) a.push_back(without_timings(v));
    return a;
  }
  return j;
}

// Every output file of a folder in a comparable form: JSON without timings, records.csv without
// its time columns, other files as bytes; files that are timings only (trace.json, profile.json)
// and pictures are left out.
std::map<std::string, std::string> comparable(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::string name = fs::relative(e.path(), dir).string();
    // By file name: a run's own files (runs/run-NNNN/records.csv, trace.json) are read as the
    // folder's are.
    std::string base = e.path().filename().string();
    std::string ext = e.path().extension().string();
    if (base == "trace.json" || base == "profile.json" || ext == ".png" || ext == ".log") continue;
    std::string text = adequa::read_text_file(e.path());
    if (ext == ".json") {
      m[name] = without_timings(json::parse(text)).dump(1);
    } else if (base == "records.csv" || base == "records.partial.csv") {
      // Rows sorted: under the async model they are appended in completion order, which is a
      // timing too; the set of (run, frame, block, unit, bytes) rows is what must not change.
      std::istringstream in(text);
      std::string line;
      std::vector<std::string> rows;
      while (std::getline(in, line)) {
        std::vector<std::string> c;
        std::string cell;
        std::istringstream ls(line);
        while (std::getline(ls, cell, ',')) c.push_back(cell);
        c.resize(8);
        rows.push_back(c[0] + "," + c[1] + "," + c[2] + "," + c[3] + "," + c[6]);  // run,frame,block,unit,bytes
      }
      std::sort(rows.begin(), rows.end());
      std::string shape;
      for (const auto& r : rows) shape += r + "\n";
      m[name] = shape;
    } else {
      m[name] = text;
    }
  }
  return m;
}

// Runs `make(out)` twice into the same folder (paths inside the outputs then agree) and compares.
void expect_same_outputs_twice(const std::string& what, const fs::path& out, const std::string& args) {
  std::map<std::string, std::string> first;
  for (int k = 0; k < 2; ++k) {
    fs::remove_all(out);
    Result r = run_adequa(args);
    ASSERT_EQ(r.code, 0) << what << ": " << r.err;
    auto now = comparable(out);
    ASSERT_FALSE(now.empty()) << what;
    if (k == 0) {
      first = now;
      continue;
    }
    ASSERT_EQ(now.size(), first.size()) << what;
    for (const auto& [name, text] : first) EXPECT_EQ(now[name], text) << what << ": " << name << " differs between two runs";
  }
}

}  // namespace

TEST(Determinism, RenderedDatasetsAreByteIdentical) {
  expect_same_outputs_twice("panoramic", tmp_root() / "pano",
                            "dataset synth --kind panoramic --frames 40 --laps 2 --seed 3 --quiet --force --out " + q(tmp_root() / "pano"));
  expect_same_outputs_twice("stereo", tmp_root() / "stereo",
                            "dataset synth --kind stereo --frames 4 --width 320 --height 96 --seed 3 --quiet --force --out " + q(tmp_root() / "stereo"));
}

TEST(Determinism, AlgorithmRunsGiveTheSameMapsAndRecords) {
  fs::path pano = tmp_root() / "dpano", stereo = tmp_root() / "dstereo";
  ASSERT_EQ(run_adequa("dataset synth --kind panoramic --frames 120 --laps 2 --seed 5 --quiet --out " + q(pano)).code, 0);
  ASSERT_EQ(run_adequa("dataset synth --kind stereo --frames 8 --width 480 --height 160 --seed 5 --quiet --out " + q(stereo)).code, 0);
  expect_same_outputs_twice("ratslam", tmp_root() / "drat",
                            "run --algorithm ratslam --dataset " + q(pano) + " --mode cpu --runs 2 --quiet --out " + q(tmp_root() / "drat"));
  expect_same_outputs_twice("ratslam multicore", tmp_root() / "dratm",
                            "run --algorithm ratslam --dataset " + q(pano) + " --mode multicore --model async --quiet --out " + q(tmp_root() / "dratm"));
  expect_same_outputs_twice("hoofr", tmp_root() / "dhoofr",
                            "run --algorithm hoofr --dataset " + q(stereo) + " --mode cpu --quiet --out " + q(tmp_root() / "dhoofr"));
}

TEST(Determinism, PartitionMappingsAreByteIdenticalForEverySolver) {
  fs::path stg = write_stg("det.stg", 10, 13);
  for (const char* solver : {"exhaustive", "mincut", "milp", "bnb", "heft", "peft", "anneal"}) {
    for (const char* model : {"sync", "async"}) {
      fs::path out = tmp_root() / (std::string("det_") + solver + "_" + model + ".json");
      std::string first;
      for (int k = 0; k < 2; ++k) {
        Result r = run_adequa("partition --stg " + q(stg) + " --cores 3 --model " + model + " --solver " + solver + " --seed 4 --out " + q(out));
        if (k == 0 && r.code == 2 && r.err.find("applicable") != std::string::npos) break;  // solver not applicable to this model
        ASSERT_EQ(r.code, 0) << solver << " " << model << ": " << r.err;
        std::string text = adequa::read_text_file(out);
        if (k == 0) first = text;
        else EXPECT_EQ(text, first) << solver << " " << model;
      }
    }
  }
}
