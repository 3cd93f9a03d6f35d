// adequa sweep (issue 19): the sweep file's strict checks, stable job ids, a local run and its
// collect, failures reported and retried alone, a killed job that leaves no result, submit without
// sbatch and its dry run, the example sweeps, and (tests/sweep/slurm_cluster.sh) a real single-node
// Slurm cluster when its packages are installed.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;

namespace {

fs::path tmp(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("adequa_sweep_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

struct Result {
  int code;
  std::string out, err;
};

// Runs `env ENV adequa ARGS` (ENV: "" or "NAME=VALUE ...").
Result run_adequa(const std::string& args, const fs::path& dir, const std::string& env = "") {
  fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  std::string cmd = (env.empty() ? "" : "env " + env + " ") + std::string(ADEQUA_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  int rc = std::system(cmd.c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, adequa::read_text_file(out), adequa::read_text_file(err)};
}

fs::path write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p;
}

// A small synthetic sweep: the registered synthetic workload and a graph file, cpu and multicore.
fs::path synth_sweep(const fs::path& dir, const std::string& extra = "", int frames = 4) {
  write(dir / "g.json", R"({"format": "adequa.graph/1", "blocks": [
    {"id": "A", "kinds": ["cpu", "cpu_pool"], "params": {"spin_us": 300}},
    {"id": "B", "kinds": ["cpu", "cpu_pool"], "params": {"spin_us": 200}}],
    "edges": [{"from": "A", "to": "B", "bytes": 1024}]})");
  return write(dir / "s.json", R"({"format": "adequa.sweep/1", "name": "t",
    "algorithms": [{"algorithm": "synth"}, {"graph": "g.json"}],
    "mappings": {"modes": ["cpu", "multicore"]},
    "protocol": {"runs": 1, "frames": )" + std::to_string(frames) + R"(, "warmup": 0})" + extra + "}");
}

std::vector<json> jobs_of(const fs::path& out) {
  std::vector<json> v;
  std::ifstream f(out / "jobs.jsonl");
  std::string line;
  while (std::getline(f, line))
    if (!line.empty()) v.push_back(json::parse(line));
  return v;
}

}  // namespace

// ---- the sweep file --------------------------------------------------------------------------

TEST(SweepFile, BadFilesExitTwoNamingTheKey) {
  fs::path d = tmp("bad");
  fs::path s = synth_sweep(d);
  struct Case {
    std::string name, text, key;
  };
  std::string base = R"("format": "adequa.sweep/1", "algorithms": [{"algorithm": "synth"}], "protocol": {"runs": 1, "frames": 2, "warmup": 0})";
  write(d / "m.json", R"({"format": "adequa.mapping/1", "assignment": {"NoSuchBlock": "cpu0"}})");
  write(d / "afile", "x");
  std::vector<Case> cases = {
      {"unknown axis", "{" + base + R"(, "mappings": "all", "colours": ["red"]})", "colours"},
      {"unknown algorithm key", R"({"format": "adequa.sweep/1", "algorithms": [{"algorithm": "synth", "speed": 2}], "mappings": "all"})", "algorithms[0].speed"},
      {"empty grid", "{" + base + R"(, "mappings": {"modes": ["cpu"]}, "exclude": [{"algorithm": "synth"}]})", "the grid"},
      {"mapping not valid", "{" + base + R"(, "mappings": ["m.json"]})", "mappings[0]"},
      {"output is a file", "{" + base + R"(, "mappings": "all", "output": "afile"})", "output"},
      {"unknown mode", "{" + base + R"(, "mappings": {"modes": ["gpu"]}})", "mappings.modes[0]"},
      {"empty algorithms", R"({"format": "adequa.sweep/1", "algorithms": [], "mappings": "all"})", "algorithms"},
      {"unknown algorithm", R"({"format": "adequa.sweep/1", "algorithms": [{"algorithm": "nope"}], "mappings": "all"})", "algorithms[0].algorithm"},
      {"dataset missing", R"({"format": "adequa.sweep/1", "algorithms": [{"algorithm": "ratslam"}], "mappings": "all"})", "datasets"},
      {"bad protocol", "{" + base.substr(0, base.find(", \"protocol\"")) + R"(, "mappings": "all", "protocol": {"runs": 0}})", "protocol.runs"},
      {"wrong format", R"({"format": "adequa.sweep/2", "algorithms": [], "mappings": "all"})", "format"},
  };
  for (const auto& c : cases) {
    fs::path f = write(d / "bad.json", c.text);
    Result r = run_adequa("sweep plan " + f.string(), d);
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.key), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find("bad.json"), std::string::npos) << c.name << ": " << r.err;
  }
}

TEST(SweepPlan, IdsAreContentHashesStableAcrossPlansAndFolders) {
  fs::path d = tmp("ids");
  fs::path s = synth_sweep(d);
  Result a = run_adequa("sweep plan " + s.string() + " --out " + (d / "o1").string(), d);
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.out.find("4 jobs"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("0 complete (skipped), 4 to run"), std::string::npos) << a.out;
  Result b = run_adequa("sweep plan " + s.string() + " --out " + (d / "o2").string(), d);
  ASSERT_EQ(b.code, 0) << b.err;
  auto j1 = jobs_of(d / "o1"), j2 = jobs_of(d / "o2");
  ASSERT_EQ(j1.size(), 4u);
  ASSERT_EQ(j2.size(), 4u);
  std::set<std::string> ids;
  for (std::size_t i = 0; i < j1.size(); ++i) {
    EXPECT_EQ(j1[i]["id"], j2[i]["id"]);
    EXPECT_EQ(j1[i]["id"].get<std::string>().size(), 16u);
    ids.insert(j1[i]["id"].get<std::string>());
  }
  EXPECT_EQ(ids.size(), 4u);
  // A change of protocol changes every id.
  fs::path s2 = synth_sweep(d, "", 5);
  ASSERT_EQ(run_adequa("sweep plan " + s2.string() + " --out " + (d / "o3").string(), d).code, 0);
  for (const auto& j : jobs_of(d / "o3")) EXPECT_FALSE(ids.count(j["id"].get<std::string>()));
}

TEST(SweepPlan, ThePartitionersMappingIsSolvedPerPlatform) {
  fs::path d = tmp("partitioner");
  synth_sweep(d);
  // A on the pool is 3x faster, B on the cpu 2x: the partitioner splits them.
  write(d / "p.profile.json", R"({"format": "adequa.profile/1", "blocks": {"A": {"time_ms": {"cpu": 0.3, "cpu_pool": 0.1}},
    "B": {"time_ms": {"cpu": 0.2, "cpu_pool": 0.4}}}})");
  fs::path s = write(d / "p.json", R"({"format": "adequa.sweep/1", "name": "p", "algorithms": [{"graph": "g.json"}],
    "mappings": {"modes": ["cpu"], "partitioner": {"profile": "p.profile.json", "model": "sync"}},
    "protocol": {"runs": 1, "frames": 3, "warmup": 0}})");
  Result r = run_adequa("sweep plan " + s.string() + " --out " + (d / "out").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  auto jobs = jobs_of(d / "out");
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[1]["axes"]["mapping"], "partitioner");
  EXPECT_EQ(jobs[1]["spec"]["mapping"]["assignment"], (json{{"A", "pool0"}, {"B", "cpu0"}}));
  // A profile without a block of the graph is refused, naming the key.
  write(d / "p.profile.json", R"({"format": "adequa.profile/1", "blocks": {"A": {"time_ms": {"cpu": 0.3}}}})");
  Result bad = run_adequa("sweep plan " + s.string() + " --out " + (d / "out2").string(), d);
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_NE(bad.err.find("mappings.partitioner"), std::string::npos) << bad.err;
}

// ---- sweep run and collect -------------------------------------------------------------------

TEST(SweepRun, RunsLocallyThenSkipsCompleteJobsAndCollects) {
  fs::path d = tmp("run");
  fs::path s = synth_sweep(d);
  fs::path out = d / "out";
  Result r = run_adequa("sweep run " + s.string() + " -j 2 --out " + out.string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("4 done, 0 failed, 0 left"), std::string::npos) << r.err;
  auto jobs = jobs_of(out);
  ASSERT_EQ(jobs.size(), 4u);
  for (const auto& j : jobs) {
    fs::path jd = out / "jobs" / j["id"].get<std::string>();
    EXPECT_TRUE(fs::exists(jd / "job.json")) << jd;
    EXPECT_TRUE(fs::exists(jd / "records.csv")) << jd;
    EXPECT_TRUE(fs::exists(out / "logs" / (j["id"].get<std::string>() + ".log")));
  }
  for (const auto& e : fs::directory_iterator(out / "jobs")) EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  // A second plan skips them all, with an estimate basis.
  Result p = run_adequa("sweep plan " + s.string() + " --out " + out.string(), d);
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("4 complete (skipped), 0 to run"), std::string::npos) << p.out;
  Result again = run_adequa("sweep run " + s.string() + " --out " + out.string(), d);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("0 done, 0 failed, 4 complete before"), std::string::npos) << again.out;

  Result c = run_adequa("sweep collect " + s.string() + " --out " + out.string() + " --no-plots", d);
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("4 of 4 jobs complete, 0 failed, 0 missing"), std::string::npos) << c.out;
  std::string csv = adequa::read_text_file(out / "collect" / "results.csv");
  EXPECT_EQ(csv.rfind("job,algorithm,preset,extractor,compat,dataset,seed,mapping,platform,profile,runs,frames,warmup,model,block,unit,statistic,value\n", 0), 0u);
  json res = adequa::load_json_file(out / "collect" / "results.json");
  ASSERT_EQ(res["jobs"].size(), 4u);
  std::size_t rows = res["rows"].size();
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), long(rows + 1));
  // Per job the blocks' mean and n; the two blocks of g.json ran 4 frames each.
  int g_mean_rows = 0;
  for (const auto& row : res["rows"]) {
    ASSERT_EQ(row.size(), 18u);
    if (row[1] == "g" && row[14] == "A" && row[16] == "n") {
      EXPECT_EQ(row[17].get<double>(), 4.0);
      ++g_mean_rows;
    }
  }
  EXPECT_EQ(g_mean_rows, 2);  // cpu and multicore
  // The synthetic workload's output checksum does not depend on the mapping.
  std::map<std::string, std::set<std::string>> checksums;
  for (auto it = res["jobs"].begin(); it != res["jobs"].end(); ++it)
    checksums[it.value()["axes"]["algorithm"].get<std::string>()].insert(it.value()["outputs"]["output_checksum"].dump());
  for (const auto& [alg, cs] : checksums) EXPECT_EQ(cs.size(), 1u) << alg;
  json summary = adequa::load_json_file(out / "collect" / "collect.json");
  ASSERT_EQ(summary["mappings"].size(), 2u);  // one ranking per algorithm
  for (const auto& g : summary["mappings"]) {
    ASSERT_TRUE(g.contains("validation")) << g.dump();
    EXPECT_EQ(g["validation"]["metrics"]["all"]["n"], 2) << g.dump();          // both predicted
    EXPECT_EQ(g["validation"]["metrics"]["out_of_sample"]["n"], 0) << g.dump();  // both fitted on
  }
}

TEST(SweepCollect, ValidatesEveryMappingOutOfSample) {
  fs::path d = tmp("validate");
  synth_sweep(d);
  // Two blocks of known cost, each on cpu0 or pool0: 4 mappings, 2 of them single-kind (the fit).
  fs::path s = write(d / "v.json", R"({"format": "adequa.sweep/1", "name": "v", "algorithms": [{"graph": "g.json"}],
    "mappings": {"modes": ["cpu", "multicore"], "all": true}, "protocol": {"runs": 2, "frames": 10, "warmup": 1}})");
  fs::path out = d / "out";
  Result r = run_adequa("sweep run " + s.string() + " --out " + out.string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  Result c = run_adequa("sweep collect " + s.string() + " --out " + out.string() + " --no-plots", d);
  ASSERT_EQ(c.code, 0) << c.err;
  json summary = adequa::load_json_file(out / "collect" / "collect.json");
  ASSERT_EQ(summary["mappings"].size(), 1u);
  const json& g = summary["mappings"][0];
  ASSERT_EQ(g["mappings"].size(), 4u) << g.dump();
  const json& v = g["validation"];
  ASSERT_FALSE(v.contains("error")) << v.dump();
  EXPECT_EQ(v["fit"].size(), 2u);
  EXPECT_EQ(v["metrics"]["all"]["n"], 4);
  EXPECT_EQ(v["metrics"]["out_of_sample"]["n"], 2);
  // In sample the model is fitted on the job's own blocks, and a sync frame is the sum of its
  // blocks: the prediction equals the measurement. Out of sample it is a prediction (no absolute
  // check: this machine may be loaded).
  for (auto it = v["jobs"].begin(); it != v["jobs"].end(); ++it) {
    const json& j = it.value();
    ASSERT_TRUE(j.contains("predicted_ms")) << it.key() << j.dump();
    EXPECT_GT(j["predicted_ms"].get<double>(), 0.0);
    if (j["in_sample"].get<bool>()) {
      EXPECT_NEAR(j["predicted_ms"].get<double>(), j["measured_ms"].get<double>(), 1e-6 * j["measured_ms"].get<double>()) << it.key();
    }
  }
  ASSERT_TRUE(v["partitioner"].contains("job"));
  EXPECT_FALSE(v["partitioner"]["job"].is_null()) << v["partitioner"].dump();  // its choice is one of the 4
  std::string md = adequa::read_text_file(out / "collect" / "mappings.md");
  EXPECT_NE(md.find("Out of sample: n 2"), std::string::npos) << md;
}

TEST(SweepRun, AFailedJobIsReportedWithItsLogAndRetriedAlone) {
  fs::path d = tmp("fail");
  fs::path s = synth_sweep(d);
  fs::path out = d / "out";
  Result r = run_adequa("sweep run " + s.string() + " -j 2 --out " + out.string(), d, "ADEQUA_SWEEP_FAIL=2");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("3 done, 1 failed"), std::string::npos) << r.err;
  auto jobs = jobs_of(out);
  const std::string failed_id = jobs[2]["id"];
  EXPECT_TRUE(fs::exists(out / "failed" / (failed_id + ".json")));
  EXPECT_FALSE(fs::exists(out / "jobs" / failed_id));
  Result c = run_adequa("sweep collect " + s.string() + " --out " + out.string() + " --no-plots", d);
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("3 of 4 jobs complete, 1 failed, 0 missing"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find(failed_id), std::string::npos);
  EXPECT_NE(c.out.find("logs/" + failed_id + ".log"), std::string::npos) << c.out;
  EXPECT_NE(adequa::read_text_file(out / "logs" / (failed_id + ".log")).find("ADEQUA_SWEEP_FAIL"), std::string::npos);
  Result st = run_adequa("sweep status " + s.string() + " --out " + out.string(), d);
  EXPECT_NE(st.out.find("3 complete, 1 failed, 0 missing"), std::string::npos) << st.out;
  // Submitting again (dry run) would submit only that job; running again runs only it.
  Result dry = run_adequa("sweep submit " + s.string() + " --slurm --dry-run --out " + out.string(), d);
  ASSERT_EQ(dry.code, 0) << dry.err;
  EXPECT_NE(dry.out.find("#SBATCH --array=0-0\n"), std::string::npos) << dry.out;
  // The plan estimates the job left from the three results of the same algorithm.
  Result p = run_adequa("sweep plan " + s.string() + " --out " + out.string(), d);
  EXPECT_NE(p.out.find("3 complete (skipped), 1 to run"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("estimated time of the 1 jobs to run"), std::string::npos) << p.out;
  Result again = run_adequa("sweep run " + s.string() + " --out " + out.string(), d);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.out.find("1 done, 0 failed, 3 complete before"), std::string::npos) << again.out;
  EXPECT_FALSE(fs::exists(out / "failed" / (failed_id + ".json")));
}

TEST(SweepRun, AKilledJobLeavesNoResult) {
  fs::path d = tmp("kill");
  fs::path s = synth_sweep(d, "", 200000);
  fs::path out = d / "out";
  ASSERT_EQ(run_adequa("sweep plan " + s.string() + " --out " + out.string(), d).code, 0);
  const std::string id = jobs_of(out)[1]["id"];
  for (int sig : {SIGKILL, SIGTERM}) {
    pid_t pid = ::fork();
    if (pid == 0) {
      ::execl(ADEQUA_BINARY, ADEQUA_BINARY, "sweep", "task", s.c_str(), "--out", out.c_str(), "--job", id.c_str(), (char*)nullptr);
      ::_exit(127);
    }
    // Wait until the session has committed a run's worth of records in its temporary folder.
    bool started = false;
    for (int i = 0; i < 400 && !started; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(out / "jobs", ec))
        if (e.path().filename().string().rfind("." + id + ".tmp.", 0) == 0 &&
            e.path().filename().string().size() > std::to_string(pid).size() &&
            e.path().filename().string().substr(e.path().filename().string().size() - std::to_string(pid).size() - 1) == "." + std::to_string(pid) &&
            fs::exists(e.path() / "manifest.json"))
          started = true;
    }
    ASSERT_TRUE(started);
    ::kill(pid, sig);
    int st = 0;
    ::waitpid(pid, &st, 0);
    EXPECT_FALSE(fs::exists(out / "jobs" / id)) << sig;
    Result c = run_adequa("sweep collect " + s.string() + " --out " + out.string() + " --no-plots", d);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.out.find("0 of 4 jobs complete"), std::string::npos) << c.out;
    json rows = adequa::load_json_file(out / "collect" / "results.json")["rows"];
    EXPECT_EQ(rows.size(), 0u);
    if (sig == SIGTERM) {
      EXPECT_EQ(WEXITSTATUS(st), 130);
      std::size_t temps = 0;
      for (const auto& e : fs::directory_iterator(out / "jobs")) temps += e.path().filename().string().rfind("." + id, 0) == 0;
      EXPECT_EQ(temps, 1u);  // the SIGKILLed one's; SIGTERM removed its own
    }
  }
}

TEST(SweepRun, ADatasetFolderIsHashedAndAChangeAfterThePlanFailsTheJob) {
  fs::path d = tmp("folder");
  Result g = run_adequa("dataset synth --kind panoramic --frames 12 --seed 3 --out " + (d / "world").string(), d);
  ASSERT_EQ(g.code, 0) << g.err;
  fs::path s = write(d / "f.json", R"({"format": "adequa.sweep/1", "name": "f",
    "algorithms": [{"algorithm": "ratslam", "preset": "new_college"}], "datasets": [{"folder": "world"}],
    "mappings": {"modes": ["cpu"]}, "protocol": {"runs": 1, "frames": 6, "warmup": 1}})");
  fs::path out = d / "out";
  ASSERT_EQ(run_adequa("sweep plan " + s.string() + " --out " + out.string(), d).code, 0);
  auto jobs = jobs_of(out);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0]["axes"]["dataset"], "world");
  // The dataset changes between the plan and the task: the task refuses it.
  write(d / "world" / "extra.txt", "changed");
  Result t = run_adequa("sweep task " + s.string() + " --out " + out.string() + " --index 0", d);
  EXPECT_EQ(t.code, 1) << t.err;
  EXPECT_NE(adequa::read_text_file(out / "logs" / (jobs[0]["id"].get<std::string>() + ".log")).find("changed since the plan"), std::string::npos);
  fs::remove(d / "world" / "extra.txt");
  Result ok = run_adequa("sweep task " + s.string() + " --out " + out.string() + " --index 0", d);
  ASSERT_EQ(ok.code, 0) << ok.err;
  json rec = adequa::load_json_file(out / "jobs" / jobs[0]["id"].get<std::string>() / "job.json");
  EXPECT_EQ(rec["status"], "complete");
  EXPECT_TRUE(rec["outputs"]["files"].contains("experience_map.json")) << rec["outputs"].dump();
  EXPECT_FALSE(fs::exists(out / "failed" / (jobs[0]["id"].get<std::string>() + ".json")));
}

// ---- Slurm without Slurm ---------------------------------------------------------------------

TEST(SweepSubmit, WithoutSbatchOnThePathExitsTwo) {
  fs::path d = tmp("nosbatch");
  fs::path s = synth_sweep(d);
  fs::create_directories(d / "emptybin");
  Result r = run_adequa("sweep submit " + s.string() + " --slurm --out " + (d / "out").string(), d, "PATH=" + (d / "emptybin").string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("sbatch"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("PATH"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "out" / "slurm"));
}

TEST(SweepSubmit, DryRunPrintsTheArrayScript) {
  fs::path d = tmp("dry");
  fs::path s = synth_sweep(d);
  Result r = run_adequa("sweep submit " + s.string() + " --slurm --dry-run --max-parallel 2 --partition short --time 0:10:00 --out " +
                            (d / "out").string(),
                        d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("#SBATCH --array=0-3%2\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("#SBATCH --partition=short\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("#SBATCH --time=0:10:00\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sweep task"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--index \"$SLURM_ARRAY_TASK_ID\""), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d / "out" / "slurm" / "submit-000.sh"));
  // Fewer cores per task than a multicore job owns is refused.
  Result few = run_adequa("sweep submit " + s.string() + " --slurm --dry-run --cpus-per-task 1 --out " + (d / "out").string(), d);
  if (std::thread::hardware_concurrency() > 1) {
    EXPECT_EQ(few.code, 2) << few.err;
    EXPECT_NE(few.err.find("--cpus-per-task 1"), std::string::npos) << few.err;
  }
}

// ---- the examples ----------------------------------------------------------------------------

TEST(SweepExamples, ThePlansOfTheExamplesExpand) {
  fs::path d = tmp("examples");
  for (const char* name : {"ratslam-validate", "callgrind-profiles"}) {
    fs::path f = fs::path(ADEQUA_SOURCE_DIR) / "scenarios" / "sweeps" / (std::string(name) + ".json");
    Result r = run_adequa("sweep plan " + f.string() + " --out " + (d / name).string(), d);
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    EXPECT_GE(jobs_of(d / name).size(), 3u) << name;
  }
}

// The three examples run and collect (several minutes: `scripts/test --slow`).
TEST(SweepExamples, SlowTheExamplesRunAndCollect) {
  fs::path d = tmp("examples_run");
  for (const char* name : {"callgrind-profiles", "hoofr-worlds", "ratslam-validate"}) {
    fs::path f = fs::path(ADEQUA_SOURCE_DIR) / "scenarios" / "sweeps" / (std::string(name) + ".json");
    fs::path out = d / name;
    Result r = run_adequa("sweep run " + f.string() + " -j 2 --out " + out.string(), d);
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    Result c = run_adequa("sweep collect " + f.string() + " --out " + out.string() + " --json", d);
    ASSERT_EQ(c.code, 0) << name << ": " << c.err;
    json summary = json::parse(c.out);
    EXPECT_EQ(summary["complete"], summary["jobs"]) << name;
    EXPECT_GT(summary["rows"].get<int>(), 0) << name;
    EXPECT_TRUE(summary["failed"].empty()) << name;
  }
}

// ---- a real Slurm ----------------------------------------------------------------------------

TEST(SweepSlurm, ARealSingleNodeClusterRunsTheSweep) {
  fs::path d = tmp("slurm");
  std::string cmd = "bash " + (fs::path(ADEQUA_SOURCE_DIR) / "tests" / "sweep" / "slurm_cluster.sh").string() + " " + ADEQUA_BINARY + " " +
                    d.string() + " >" + (d / "log.txt").string() + " 2>&1";
  int rc = std::system(cmd.c_str());
  int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::string log = adequa::read_text_file(d / "log.txt");
  if (code == 77) GTEST_SKIP() << log.substr(log.size() > 400 ? log.size() - 400 : 0);
  EXPECT_EQ(code, 0) << log;
}
