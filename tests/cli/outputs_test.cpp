// Issue 23: resume that checks what it resumes, a lock on every output folder, --out paths that
// are not folders (or files) the command may replace, and mappings the executor cannot run.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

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
    fs::path p = fs::temp_directory_path() / ("adequa_outputs_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

Result run_adequa(const std::string& args) {
  fs::path out = tmp_root() / "stdout.txt", err = tmp_root() / "stderr.txt";
  std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " >" + q(out) + " 2>" + q(err);
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

fs::path write(const std::string& name, const std::string& content) {
  fs::path p = tmp_root() / name;
  std::ofstream(p) << content;
  return p;
}

// A synthetic graph whose frames take a few milliseconds.
fs::path small_graph(const std::string& name, int blocks = 3, int seed = 5) {
  fs::path g = tmp_root() / name;
  Result r = run_adequa("graph synth --blocks " + std::to_string(blocks) + " --seed " + std::to_string(seed) +
                        " --max-mflop 0.2 --max-stream-mib 0.05 --out " + q(g));
  EXPECT_EQ(r.code, 0) << r.err;
  return g;
}

// Drops the last committed run, as a SIGKILL before its commit would have.
void uncommit_last_run(const fs::path& out, int run) {
  ASSERT_TRUE(fs::exists(out / "runs" / ("run-000" + std::to_string(run))));
  fs::remove_all(out / "runs" / ("run-000" + std::to_string(run)));
}

}  // namespace

// Every input that decides the results, changed, is refused by --resume, naming it; unchanged,
// the run resumes; --force-resume accepts a difference and the summary says so.
TEST(Resume, RefusesEachChangedInputAndNamesIt) {
  fs::path g = small_graph("rg.json");
  const std::string graph_text = adequa::read_text_file(g);
  fs::path out = tmp_root() / "resume";
  const std::string base = "run --graph " + q(g) + " --runs 3 --frames 3 --quiet --out " + q(out);
  ASSERT_EQ(run_adequa(base + " --mode cpu").code, 0);

  struct Case {
    std::string what, args, message;
  };
  fs::path plat = write("plat.json", R"({"format": "adequa.platform/1", "name": "other", "units": [
    {"id": "cpu0", "kind": "cpu", "memory": "host", "threads": 1}], "links": []})");
  std::vector<Case> cases = {
      {"--frames", "run --graph " + q(g) + " --runs 3 --frames 4 --quiet --mode cpu --resume --out " + q(out),
       "--resume: --frames differs from the run being resumed (4 now, 3 in "},
      {"--runs", "run --graph " + q(g) + " --runs 5 --frames 3 --quiet --mode cpu --resume --out " + q(out), "--runs differs"},
      {"--warmup", base + " --mode cpu --warmup 2 --resume", "--warmup differs"},
      {"--model", base + " --mode cpu --model async --resume", "--model"},
      {"--mode", base + " --mode multicore --resume", "the mapping differs from the run being resumed (--mode multicore: hash "},
      {"--platform", base + " --mode cpu --platform " + q(plat) + " --resume", "the platform differs from the run being resumed (" + plat.string() + ": hash "},
  };
  for (const auto& c : cases) {
    Result r = run_adequa(c.args);
    EXPECT_EQ(r.code, 2) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find("--force-resume"), std::string::npos) << c.what << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  // The graph file edited in place (a block's work changed).
  json gj = json::parse(graph_text);
  gj["blocks"][0]["params"]["flops"] = gj["blocks"][0]["params"]["flops"].get<std::uint64_t>() * 2;
  adequa::write_file_atomic(g, adequa::dump_pretty(gj));
  Result edited = run_adequa(base + " --mode cpu --resume");
  EXPECT_EQ(edited.code, 2) << edited.err;
  EXPECT_NE(edited.err.find("--resume: the graph differs from the run being resumed (" + g.string() + ": hash "), std::string::npos)
      << edited.err;
  EXPECT_NE(edited.err.find(" now, "), std::string::npos);
  EXPECT_NE(edited.err.find((out / "manifest.json").string()), std::string::npos) << edited.err;
  // Nothing was changed by the refusals: the three runs are still there, whole.
  json s = adequa::load_json_file(out / "summary.json");
  EXPECT_EQ(s["runs_complete"], 3);
  EXPECT_EQ(s["frames"], 3);

  // Unchanged inputs: the run resumes (here after its last run was lost, as a kill before its
  // commit would lose it).
  adequa::write_file_atomic(g, graph_text);
  uncommit_last_run(out, 2);
  Result same = run_adequa(base + " --mode cpu --resume --json");
  ASSERT_EQ(same.code, 0) << same.err;
  json s2 = json::parse(same.out);
  EXPECT_EQ(s2["runs_complete"], 3);
  EXPECT_EQ(s2["resumed_from_run"], 2);
  EXPECT_FALSE(s2.contains("forced_resume"));

  // --force-resume accepts the edited graph and records it.
  adequa::write_file_atomic(g, adequa::dump_pretty(gj));
  uncommit_last_run(out, 2);
  Result forced = run_adequa(base + " --mode cpu --force-resume --json");
  ASSERT_EQ(forced.code, 0) << forced.err;
  json s3 = json::parse(forced.out);
  EXPECT_EQ(s3["runs_complete"], 3);
  EXPECT_EQ(s3["forced_resume"], json::array({"graph"}));
  EXPECT_NE(forced.err.find("--force-resume: accepting the difference of the graph"), std::string::npos) << forced.err;
  EXPECT_EQ(adequa::load_json_file(out / "manifest.json")["forced_resume"], json::array({"graph"}));
  // and the next plain --resume compares with what was accepted
  Result after = run_adequa(base + " --mode cpu --resume");
  EXPECT_EQ(after.code, 0) << after.err;
  adequa::write_file_atomic(g, graph_text);
}

TEST(Resume, RefusesAnEditedMappingFileAndAnotherDepth) {
  fs::path g = small_graph("rm.json", 2, 6);
  fs::path m = write("rm.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"B0": "cpu0", "B1": "cpu0"}})");
  fs::path out = tmp_root() / "resume_mapping";
  const std::string args = "run --graph " + q(g) + " --mapping " + q(m) + " --runs 2 --frames 3 --model async --depth 2 --quiet --out " + q(out);
  ASSERT_EQ(run_adequa(args).code, 0);
  Result depth = run_adequa("run --graph " + q(g) + " --mapping " + q(m) + " --runs 2 --frames 3 --model async --depth 3 --quiet --resume --out " + q(out));
  EXPECT_EQ(depth.code, 2) << depth.err;
  EXPECT_NE(depth.err.find("--resume: --depth differs from the run being resumed (3 now, 2 in "), std::string::npos) << depth.err;
  write("rm.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"B0": "cpu0", "B1": "pool0"}})");
  Result edited = run_adequa(args + " --resume");
  EXPECT_EQ(edited.code, 2) << edited.err;
  EXPECT_NE(edited.err.find("--resume: the mapping differs from the run being resumed (" + m.string() + ": hash "), std::string::npos)
      << edited.err;
  write("rm.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"B0": "cpu0", "B1": "cpu0"}})");
  uncommit_last_run(out, 1);
  Result same = run_adequa(args + " --resume --json");
  ASSERT_EQ(same.code, 0) << same.err;
  EXPECT_EQ(json::parse(same.out)["runs_complete"], 2);
}

TEST(Resume, RefusesAnotherPresetOrDataset) {
  fs::path d1 = tmp_root() / "pano1", d2 = tmp_root() / "pano2";
  ASSERT_EQ(run_adequa("dataset synth --kind panoramic --frames 12 --laps 1 --seed 1 --quiet --out " + q(d1)).code, 0);
  ASSERT_EQ(run_adequa("dataset synth --kind panoramic --frames 12 --laps 1 --seed 2 --quiet --out " + q(d2)).code, 0);
  fs::path out = tmp_root() / "resume_rs";
  auto args = [&](const std::string& preset, const fs::path& data) {
    return "run --algorithm ratslam --preset " + preset + " --dataset " + q(data) + " --mode cpu --runs 2 --frames 4 --quiet --out " + q(out);
  };
  ASSERT_EQ(run_adequa(args("new_college", d1)).code, 0);
  Result preset = run_adequa(args("irat", d1) + " --resume");
  EXPECT_EQ(preset.code, 2) << preset.err;
  EXPECT_NE(preset.err.find("--resume: the preset differs from the run being resumed (irat: hash "), std::string::npos) << preset.err;
  Result data = run_adequa(args("new_college", d2) + " --resume");
  EXPECT_EQ(data.code, 2) << data.err;
  EXPECT_NE(data.err.find("--resume: the dataset differs from the run being resumed (" + d2.string() + ": hash "), std::string::npos) << data.err;
  // A copy of the same dataset (other path, other times) is the same input.
  fs::path d1copy = tmp_root() / "pano1copy";
  fs::copy(d1, d1copy, fs::copy_options::recursive);
  uncommit_last_run(out, 1);
  Result copy = run_adequa(args("new_college", d1copy) + " --resume --json");
  ASSERT_EQ(copy.code, 0) << copy.err;
  EXPECT_EQ(json::parse(copy.out)["runs_complete"], 2);
}

// A folder written before this check existed (no fingerprint) is not resumed.
TEST(Resume, RefusesAFolderWithoutInputHashes) {
  fs::path g = small_graph("old.json");
  fs::path out = tmp_root() / "old";
  ASSERT_EQ(run_adequa("run --graph " + q(g) + " --mode cpu --runs 2 --frames 2 --quiet --out " + q(out)).code, 0);
  fs::remove(out / "manifest.json");
  json s = adequa::load_json_file(out / "summary.json");
  s.erase("fingerprint");
  adequa::write_file_atomic(out / "summary.json", adequa::dump_pretty(s));
  Result r = run_adequa("run --graph " + q(g) + " --mode cpu --runs 2 --frames 2 --quiet --resume --out " + q(out));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("a results folder without input hashes"), std::string::npos) << r.err;
}

// Two `adequa run` into one folder: the second exits 2 naming the first's pid, and the first's
// results are whole.
TEST(OutputLock, SecondWriterExitsTwoNamingTheHolderAndTheFirstIsIntact) {
  fs::path g = small_graph("lock.json", 3, 7);
  fs::path out = tmp_root() / "locked";
  const std::string first = std::string(ADEQUA_BINARY) + " run --graph " + g.string() + " --mode cpu --runs 30 --frames 200 --quiet --out " +
                            out.string();
  pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", ("exec " + first + " >/dev/null 2>&1").c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the first holds the lock (its pid is in the lock file).
  const std::string me = std::to_string(pid);
  bool held = false;
  for (int i = 0; i < 1200 && !held; ++i) {
    std::ifstream f(out / ".adequa.lock");
    std::string s;
    f >> s;
    held = s == me;
    if (!held) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_TRUE(held) << "the first run never took the lock";
  Result second = run_adequa("run --graph " + q(g) + " --mode cpu --runs 2 --frames 2 --quiet --out " + q(out));
  Result resumer = run_adequa("run --graph " + q(g) + " --mode cpu --runs 30 --frames 200 --quiet --resume --out " + q(out));
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, WNOHANG), 0) << "the first run ended before the others tried: make it longer";
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  for (const Result* r : {&second, &resumer}) {
    EXPECT_EQ(r->code, 2) << r->err;
    EXPECT_NE(r->err.find("a folder in use by another adequa (pid " + me + ","), std::string::npos) << r->err;
  }
  json s = adequa::load_json_file(out / "summary.json");
  EXPECT_EQ(s["runs_complete"], 30);
  EXPECT_EQ(s["runs_requested"], 30);
  std::string rec = adequa::read_text_file(out / "records.csv");
  EXPECT_EQ(std::count(rec.begin(), rec.end(), '\n'), 1 + 30 * 200 * 3);
  // Released at the end: the lock file is empty and the folder can be written again.
  EXPECT_EQ(adequa::read_text_file(out / ".adequa.lock"), "");
  EXPECT_EQ(run_adequa("run --graph " + q(g) + " --mode cpu --runs 30 --frames 200 --quiet --resume --out " + q(out)).code, 0);
}

// --out that names something other than a folder the command may replace.
TEST(OutputPaths, FifosSymlinksAndForeignFoldersAreRefused) {
  fs::path g = small_graph("paths.json");
  fs::path fifo = tmp_root() / "fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  fs::path to_fifo = tmp_root() / "link_to_fifo";
  fs::create_symlink(fifo, to_fifo);
  fs::path dangling = tmp_root() / "dangling";
  fs::create_symlink(tmp_root() / "nowhere" / "x", dangling);
  struct Case {
    std::string what, args, message;
  };
  std::vector<Case> cases = {
      {"run into a FIFO", "run --graph " + q(g) + " --mode cpu --out " + q(fifo), "--out " + fifo.string() + ": found a FIFO, expected a folder"},
      {"graph synth into a FIFO", "graph synth --blocks 3 --out " + q(fifo), "--out " + fifo.string() + ": found a FIFO, expected a regular file"},
      {"graph synth via a symlink to a FIFO", "graph synth --blocks 3 --out " + q(to_fifo), "found a symlink to a FIFO (" + fifo.string() + ")"},
      {"partition via a symlink to a FIFO", "partition --graph " + q(g) + " --out " + q(to_fifo), "found a symlink to a FIFO"},
      {"run into a dangling symlink", "run --graph " + q(g) + " --mode cpu --out " + q(dangling), "found a symlink to a missing target"},
      {"dataset synth into a FIFO", "dataset synth --kind panoramic --frames 4 --quiet --force --out " + q(fifo), "found a FIFO, expected a folder"},
      {"profile into a FIFO", "profile --graph " + q(g) + " --frames 1 --out " + q(fifo), "found a FIFO, expected a folder"},
      {"run into the root", "run --graph " + q(g) + " --mode cpu --out /", "--out /: found the filesystem root"},
  };
  for (const auto& c : cases) {
    Result r = run_adequa(c.args);
    EXPECT_EQ(r.code, 2) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.what << ": " << r.err;
    struct stat st{};
    ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode)) << c.what << ": the FIFO was replaced";
    ASSERT_EQ(::lstat(to_fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISLNK(st.st_mode)) << c.what << ": the symlink was replaced";
  }
  EXPECT_FALSE(fs::exists(tmp_root() / "nowhere"));

  // A symlink to a folder is resolved, and the command says so.
  fs::path real = tmp_root() / "real_results";
  fs::create_directories(real);
  fs::path link = tmp_root() / "results_link";
  fs::create_symlink(real, link);
  Result viaLink = run_adequa("run --graph " + q(g) + " --mode cpu --frames 2 --quiet --out " + q(link));
  ASSERT_EQ(viaLink.code, 0) << viaLink.err;
  EXPECT_NE(viaLink.err.find("is a symlink: writing into its target " + fs::canonical(real).string()), std::string::npos) << viaLink.err;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_TRUE(fs::exists(real / "summary.json"));

  // A non-empty folder that holds no Adequa results: refused, unless --force.
  fs::path foreign = tmp_root() / "thesis";
  fs::create_directories(foreign);
  write("thesis/chapter1.tex", "precious");
  Result refused = run_adequa("run --graph " + q(g) + " --mode cpu --frames 2 --quiet --out " + q(foreign));
  EXPECT_EQ(refused.code, 2) << refused.err;
  EXPECT_NE(refused.err.find("found a non-empty folder that holds no Adequa results"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(foreign / "summary.json"));
  EXPECT_FALSE(fs::exists(foreign / ".adequa.lock"));
  // dataset synth --force never deletes a folder that is not a dataset
  Result ds = run_adequa("dataset synth --kind panoramic --frames 4 --quiet --force --out " + q(foreign));
  EXPECT_EQ(ds.code, 2) << ds.err;
  EXPECT_NE(ds.err.find("found a non-empty folder that is not a dataset"), std::string::npos) << ds.err;
  EXPECT_EQ(adequa::read_text_file(foreign / "chapter1.tex"), "precious");
  Result forced = run_adequa("run --graph " + q(g) + " --mode cpu --frames 2 --quiet --force --out " + q(foreign));
  EXPECT_EQ(forced.code, 0) << forced.err;
  EXPECT_EQ(adequa::read_text_file(foreign / "chapter1.tex"), "precious");
  // ... while a dataset is replaced with --force
  fs::path data = tmp_root() / "replaceable";
  ASSERT_EQ(run_adequa("dataset synth --kind panoramic --frames 4 --quiet --out " + q(data)).code, 0);
  EXPECT_EQ(run_adequa("dataset synth --kind panoramic --frames 5 --quiet --force --out " + q(data)).code, 0);
}

// `run --mapping` runs what the mapping says or refuses it: the executor cannot split a block's
// work between units, so a split mapping is refused naming the block and the split; the summary
// records the mapping that ran.
TEST(MappingSplit, ASplitIsRefusedAndTheSummaryRecordsTheMappingThatRan) {
  fs::path g = write("split_graph.json", R"({"format": "adequa.graph/1", "blocks": [
    {"id": "A", "kinds": ["cpu", "cpu_pool"], "splittable": true}, {"id": "B", "kinds": ["cpu"]}],
    "edges": [{"from": "A", "to": "B", "bytes": 64}]})");
  fs::path split = write("split.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"A": "pool0", "B": "cpu0"},
    "split": {"A": {"cpu0": 0.32, "pool0": 0.68}}})");
  fs::path out = tmp_root() / "split";
  Result r = run_adequa("run --graph " + q(g) + " --mapping " + q(split) + " --frames 2 --quiet --out " + q(out));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(split.string() + ": split.A: found a split of block A between cpu0 32 % and pool0 68 %, expected every block wholly on one unit"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  fs::path conflict = write("conflict.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"A": "pool0", "B": "cpu0"},
    "split": {"A": {"cpu0": 1, "pool0": 0}}})");
  Result c = run_adequa("run --graph " + q(g) + " --mapping " + q(conflict) + " --frames 2 --quiet --out " + q(out));
  EXPECT_EQ(c.code, 2) << c.err;
  EXPECT_NE(c.err.find("split.A: found all of block A given to cpu0 while assignment.A is pool0"), std::string::npos) << c.err;
  // A "split" that gives the whole block to its assigned unit is that assignment: it runs, and the
  // summary says what ran.
  fs::path whole = write("whole.mapping.json", R"({"format": "adequa.mapping/1", "assignment": {"A": "pool0", "B": "cpu0"},
    "split": {"A": {"cpu0": 0, "pool0": 1}}})");
  Result ok = run_adequa("run --graph " + q(g) + " --mapping " + q(whole) + " --frames 2 --quiet --json --out " + q(out));
  ASSERT_EQ(ok.code, 0) << ok.err;
  json s = json::parse(ok.out);
  EXPECT_EQ(s["mapping"]["assignment"], json({{"A", "pool0"}, {"B", "cpu0"}}));
  EXPECT_EQ(s["stats"]["blocks"]["A"]["unit"], "pool0");
  EXPECT_EQ(adequa::load_json_file(out / "mapping.json")["assignment"], s["mapping"]["assignment"]);
}
