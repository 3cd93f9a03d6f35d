// Crash-safe run records (issue 23, item 2): `adequa run` and its `--resume`s killed with SIGKILL
// at 50 random instants (seeded). After every kill the results folder holds exactly the committed
// runs 0..k-1, each whole, none twice; the derived records.csv and summary.json never name a run
// that is not committed; and a last --resume completes with exactly --runs runs.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;

namespace {

fs::path tmp_root() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("adequa_kill_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(ADEQUA_BINARY));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = ::fork();
  if (pid == 0) {
    int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(ADEQUA_BINARY, argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_code(pid_t pid, bool* killed = nullptr) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  if (killed) *killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Row {
  int run;
  std::string frame, block;
};

std::vector<Row> rows_of(const fs::path& csv) {
  std::vector<Row> rows;
  std::istringstream in(adequa::read_text_file(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "run,frame,block,unit,start_ns,end_ns,bytes,device_ns") << csv;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string run, frame, block;
    std::getline(ls, run, ',');
    std::getline(ls, frame, ',');
    std::getline(ls, block, ',');
    rows.push_back({std::stoi(run), frame, block});
  }
  return rows;
}

// The invariant; returns k, the number of committed runs.
int check_folder(const fs::path& out, int runs, int per_run, const std::string& when) {
  SCOPED_TRACE(when);
  int k = 0;
  std::set<int> committed;
  if (fs::exists(out / "runs")) {
    for (const auto& e : fs::directory_iterator(out / "runs")) {
      std::string n = e.path().filename().string();
      if (n[0] == '.') continue;  // a temporary folder a kill left: not a run (removed by the next command)
      EXPECT_EQ(n.rfind("run-", 0), 0u) << n;
      committed.insert(std::stoi(n.substr(4)));
    }
  }
  k = int(committed.size());
  EXPECT_LE(k, runs);
  if (k > 0) {
    EXPECT_EQ(*committed.begin(), 0);
    EXPECT_EQ(*committed.rbegin(), k - 1) << "committed runs are not a prefix";
  }
  for (int r : committed) {
    char name[16];
    std::snprintf(name, sizeof name, "run-%04d", r);
    fs::path d = out / "runs" / name;
    json info = adequa::load_json_file(d / "run.json");
    EXPECT_EQ(info["run"], r);
    EXPECT_EQ(info["status"], "complete");
    auto rows = rows_of(d / "records.csv");
    EXPECT_EQ(int(rows.size()), per_run) << d;
    std::set<std::string> seen;
    for (const auto& row : rows) {
      EXPECT_EQ(row.run, r);
      EXPECT_TRUE(seen.insert(row.frame + "," + row.block).second) << "a record twice in " << d;
    }
  }
  // Derived files: whole, and naming committed runs only, each whole and once.
  if (fs::exists(out / "records.csv")) {
    std::map<int, std::set<std::string>> by_run;
    for (const auto& row : rows_of(out / "records.csv")) {
      EXPECT_TRUE(committed.count(row.run)) << "records.csv holds run " << row.run << ", not committed";
      EXPECT_TRUE(by_run[row.run].insert(row.frame + "," + row.block).second) << "run " << row.run << " twice in records.csv";
    }
    for (const auto& [r, set] : by_run) EXPECT_EQ(int(set.size()), per_run) << "run " << r << " incomplete in records.csv";
  }
  if (fs::exists(out / "summary.json")) {
    json s = json::parse(adequa::read_text_file(out / "summary.json"));  // never truncated
    std::set<int> listed;
    for (const auto& r : s["runs"]) {
      EXPECT_TRUE(listed.insert(r["run"].get<int>()).second) << "run " << r["run"] << " twice in summary.json";
      if (r["status"] == "complete") {
        EXPECT_TRUE(committed.count(r["run"].get<int>())) << "summary.json: run " << r["run"] << " complete but not committed";
      }
    }
  }
  return k;
}

}  // namespace

TEST(CrashSafety, SigkillAtRandomInstantsKeepsExactlyTheCommittedRuns) {
  const fs::path g = tmp_root() / "g.json", out = tmp_root() / "killed";
  ASSERT_EQ(wait_code(spawn({"graph", "synth", "--blocks", "3", "--seed", "4", "--max-mflop", "0.3", "--max-stream-mib", "0.05", "--out", g.string()})), 0);
  const int runs = 8, frames = 5, blocks = 3;
  const std::vector<std::string> args = {"run", "--graph", g.string(), "--mode", "cpu", "--runs", std::to_string(runs), "--frames",
                                         std::to_string(frames), "--quiet", "--out", out.string()};
  std::vector<std::string> resume = args;
  resume.push_back("--resume");

  // The command's duration here, to spread the kills over it.
  auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(wait_code(spawn(args)), 0);
  const double full_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  check_folder(out, runs, frames * blocks, "after a whole run");
  fs::remove_all(out);

  std::mt19937 rng(23);
  std::uniform_real_distribution<double> delay(0.0, full_s);
  int kills = 0, kills_in_resume = 0, attempts = 0, max_k = 0;
  while (kills < 50 && attempts < 400) {
    ++attempts;
    // A finished (or never started) folder starts over; anything else is resumed.
    bool fresh = !fs::exists(out);
    if (!fresh && fs::exists(out / "summary.json")) {
      json s = json::parse(adequa::read_text_file(out / "summary.json"));
      fresh = s["runs_complete"] == runs && !s.value("in_progress", false);
    }
    const double d = delay(rng);
    pid_t pid = spawn(fresh ? args : resume);
    std::this_thread::sleep_for(std::chrono::duration<double>(d));
    ::kill(pid, SIGKILL);
    bool killed = false;
    int code = wait_code(pid, &killed);
    if (killed) {
      ++kills;
      kills_in_resume += !fresh;
    } else {
      ASSERT_EQ(code, 0) << (fresh ? "run" : "run --resume") << " failed after " << kills << " kills";
    }
    int k = check_folder(out, runs, frames * blocks, "kill " + std::to_string(kills) + (fresh ? " (run)" : " (resume)") + " after " +
                                                           std::to_string(d) + " s");
    max_k = std::max(max_k, k);
    if (::testing::Test::HasFailure()) break;
  }
  std::printf("%d kills (%d during a --resume) in %d commands; up to %d of %d runs committed when one landed; a whole run took %.2f s\n", kills,
              kills_in_resume, attempts, max_k, runs, full_s);
  EXPECT_EQ(kills, 50);
  EXPECT_GE(kills_in_resume, 10);
  EXPECT_GT(max_k, 0) << "no kill came after a committed run";

  // A last --resume (from whatever the last kill left) completes with exactly --runs runs.
  ASSERT_EQ(wait_code(spawn(fs::exists(out) ? resume : args)), 0);
  EXPECT_EQ(check_folder(out, runs, frames * blocks, "after the last --resume"), runs);
  json s = adequa::load_json_file(out / "summary.json");
  EXPECT_EQ(s["runs_complete"], runs);
  EXPECT_EQ(int(s["runs"].size()), runs);
  EXPECT_FALSE(s.contains("in_progress"));
  EXPECT_EQ(s["stats"]["blocks"]["B0"]["time_ms"]["n"], runs * frames);
  EXPECT_EQ(int(rows_of(out / "records.csv").size()), runs * frames * blocks);
  for (const auto& e : fs::directory_iterator(out)) EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  fs::remove_all(tmp_root());
}
