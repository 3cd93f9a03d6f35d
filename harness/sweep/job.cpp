// One job of a sweep: an `adequa run` (or, with "profile": true, an `adequa profile`) into its own
// folder, committed by renaming a temporary folder (sweep.hpp).
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>

#include <fmt/format.h>

#include "harness/exec/session.hpp"
#include "harness/model/profile.hpp"
#include "harness/report/callgrind_profile.hpp"
#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/signal.hpp"

namespace adequa::sweep {
namespace fs = std::filesystem;

namespace {

// summary.json keys the session writes; the others are the algorithm's own counts (its outputs).
const std::set<std::string> kSessionKeys = {"format", "name", "mode", "model", "runs_requested", "frames", "warmup", "depth",
                                            "platform", "assignment", "mapping", "runs", "resumed_from_run", "forced_resume",
                                            "runs_complete", "interrupted", "in_progress", "wall_s", "machine", "created",
                                            "inputs", "fingerprint", "stats", "units", "trace_events_dropped"};
// Files of a result folder that hold times or inputs, not the algorithm's outputs.
const std::set<std::string> kTimingFiles = {"records.csv", "records.partial.csv", "trace.json", "summary.json", "profile.json",
                                            "manifest.json", "graph.json", "mapping.json", "platform.json", ".adequa.lock", "job.json",
                                            "status.json"};

// The algorithm's outputs: every file it wrote (not the records, statistics or inputs), hashed.
json output_files(const fs::path& dir) {
  json files = json::object();
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const fs::path rel = fs::relative(it->path(), dir, ec);
    const std::string name = it->path().filename().string();
    if (name == "runs" || name.rfind("callgrind", 0) == 0) {  // per-run records; callgrind's counts
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file(ec) || kTimingFiles.count(name)) continue;
    if (name.rfind("table1.", 0) == 0 || (name.size() > 4 && name.compare(name.size() - 4, 4, ".log") == 0)) continue;
    files[rel.generic_string()] = file_hash(it->path());
  }
  return files;
}

}  // namespace

int run_job(const fs::path& out, const Job& job, bool log, bool quiet_console) {
  const std::string host = host_name();
  if (job_complete(out, job.id)) {
    std::fprintf(stderr, "[sweep] job %s: already complete\n", job.id.c_str());
    return 0;
  }
  std::error_code ec;
  fs::create_directories(out / "jobs", ec);
  fs::create_directories(out / "logs", ec);
  fs::create_directories(out / "failed", ec);
  const fs::path log_file = out / "logs" / (job.id + ".log");
  int saved_err = -1;
  if (log) {
    int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw InputError(log_file.string(), "cannot open the job's log", "a writable output folder");
    std::fflush(stdout);
    std::fflush(stderr);
    saved_err = ::dup(2);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::close(fd);
  }
  auto to_console = [&](const std::string& line) {
    std::fprintf(stderr, "%s\n", line.c_str());
    std::fflush(stderr);
    if (saved_err >= 0 && !quiet_console) {
      std::string l = line + "\n";
      [[maybe_unused]] auto n = ::write(saved_err, l.data(), l.size());
    }
  };
  std::fprintf(stderr, "[sweep] job %s (index %zu) on %s, pid %d, %s\n%s\n", job.id.c_str(), job.index, host.c_str(), int(::getpid()),
               utc_now().c_str(), dump_pretty(job.line()).c_str());
  const fs::path tmp = out / "jobs" / fmt::format(".{}.tmp.{}.{}", job.id, host, ::getpid());
  const fs::path dst = job_dir(out, job.id);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string started = utc_now();
  auto fail = [&](const std::string& reason) {
    fs::remove_all(tmp, ec);
    json f = {{"format", "adequa.sweep-failure/1"}, {"id", job.id}, {"index", job.index}, {"axes", job.axes}, {"reason", reason},
              {"log", log_file.string()}, {"host", host}, {"pid", ::getpid()}, {"time", utc_now()}};
    write_file_atomic(out / "failed" / (job.id + ".json"), dump_pretty(f));
    to_console(fmt::format("[sweep] job {} failed: {} (log: {})", job.id, reason, log_file.string()));
  };
  try {
    const json& spec = job.spec;
    // A test hook: fail the jobs named in $ADEQUA_SWEEP_FAIL (ids or indices, comma-separated).
    if (const char* f = std::getenv("ADEQUA_SWEEP_FAIL"); f && *f) {
      std::string list = std::string(",") + f + ",";
      if (list.find("," + job.id + ",") != std::string::npos || list.find("," + std::to_string(job.index) + ",") != std::string::npos)
        throw std::runtime_error("failure injected by ADEQUA_SWEEP_FAIL (a test hook)");
    }
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp);
    std::string dataset;
    if (spec.contains("dataset") && spec["dataset"].is_object()) {
      if (spec["dataset"].contains("render")) ensure_rendered(spec["dataset"]);
      dataset = spec["dataset"]["folder"].get<std::string>();
      if (!fs::exists(dataset, ec)) throw InputError(dataset, "no such dataset folder", "the dataset the plan hashed");
      if (spec.contains("dataset_hash") && folder_manifest_hash(dataset) != spec["dataset_hash"].get<std::string>())
        throw InputError(dataset, "a dataset whose content changed since the plan", "the dataset the plan hashed (plan the sweep again)");
    }
    if (std::string g = spec.value("graph", ""); !g.empty() && spec.contains("graph_hash") &&
                                                   content_hash(Graph::load(g).to_json().dump()) != spec["graph_hash"].get<std::string>())
      throw InputError(g, "a graph file that changed since the plan", "the graph the plan hashed (plan the sweep again)");
    const json& proto = spec["protocol"];
    json stats, outputs = json::object();
    if (spec.value("profile", false)) {
      report::ProfileRequest q;
      q.algorithm = spec.value("algorithm", "");
      q.graph = spec.value("graph", "");
      q.preset = spec.value("preset", "");
      q.dataset = dataset;
      q.compat = spec.value("compat", "");
      q.extractor = spec.value("extractor", "");
      q.platform = spec["platform"].get<std::string>();
      q.mode = spec.value("mode", "cpu");
      q.frames = proto.value("frames", std::int64_t(100));
      q.warmup = proto.value("warmup", std::int64_t(0));
      q.out = tmp;
      q.program = self_exe();
      report::ProfileResult r = report::profile_under_callgrind(q);
      stats = {{"profile", r.profile.to_json()["blocks"]}};
    } else {
      std::unique_ptr<Algorithm> algo = make_algorithm(spec, dataset);
      Platform platform = Platform::load(spec["platform"].get<std::string>());
      Mapping mapping = Mapping::from_json({{"format", "adequa.mapping/1"}, {"assignment", spec["mapping"]["assignment"]}}, job.id);
      mapping.validate(algo->graph(), platform, "job " + job.id);
      SessionOptions so;
      so.exec.model = proto.value("model", "sync");
      so.exec.runs = proto.value("runs", 1);
      so.exec.frames = proto.value("frames", std::int64_t(100));
      so.exec.warmup = proto.value("warmup", std::int64_t(0));
      so.exec.depth = proto.value("depth", 2);
      so.exec.progress = false;
      so.exec.label = "job " + job.id;
      so.exec.validate();
      so.name = job.axes.value("algorithm", "");
      so.mode = spec.value("mode", "").empty() ? job.axes.value("mapping", "") : spec["mode"].get<std::string>();
      so.trace = false;
      so.force = true;  // this job made the folder a moment ago
      so.out = tmp;
      so.inputs = {{"sweep_job", job.id}};
      for (const char* k : {"algorithm", "graph", "preset", "compat", "extractor"})
        if (!spec.value(k, "").empty()) so.inputs[k] = spec[k];
      if (!dataset.empty()) so.inputs["dataset"] = dataset;
      so.inputs["platform"] = spec["platform"];
      so.inputs["mapping"] = job.axes.value("mapping", "");
      if (!spec.value("compat", "").empty()) so.options["compat"] = spec["compat"];
      if (!spec.value("extractor", "").empty()) so.options["extractor"] = spec["extractor"];
      json s = run_session(*algo, platform, mapping, so);
      stats = s["stats"];
      for (auto it = s.begin(); it != s.end(); ++it)
        if (!kSessionKeys.count(it.key()) && it.key().rfind("last_run_", 0) != 0) outputs[it.key()] = it.value();
      stats["runs_complete"] = s.value("runs_complete", 0);
      stats["frames_run"] = s.value("frames", std::int64_t(0));  // per run, after clamping to the dataset
    }
    json files = output_files(tmp);
    json record = {{"format", "adequa.sweep-job/1"},
                   {"id", job.id},
                   {"index", job.index},
                   {"status", "complete"},
                   {"axes", job.axes},
                   {"cores", job.cores},
                   {"spec", job.spec},
                   {"host", host},
                   {"started", started},
                   {"finished", utc_now()},
                   {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
                   {"stats", stats},
                   {"outputs", {{"summary", outputs}, {"files", files}, {"hash", content_hash(outputs.dump() + files.dump())}}},
                   {"log", log_file.string()}};
    if (const char* a = std::getenv("SLURM_ARRAY_JOB_ID")) record["slurm"] = {{"array_job", a}, {"task", std::getenv("SLURM_ARRAY_TASK_ID") ? std::getenv("SLURM_ARRAY_TASK_ID") : ""}};
    write_file_atomic(tmp / "job.json", dump_pretty(record));
    // The commit: a rename. When another task completed the same job first, its result stays.
    fs::rename(tmp, dst, ec);
    if (ec) {
      fs::remove_all(tmp, ec);
      if (!job_complete(out, job.id)) throw std::runtime_error("cannot rename the result into " + dst.string());
      to_console(fmt::format("[sweep] job {}: completed by another task meanwhile; its result is kept", job.id));
    }
    fs::remove(out / "failed" / (job.id + ".json"), ec);
    to_console(fmt::format("[sweep] job {} complete in {:.1f} s: {}", job.id,
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), dst.string()));
    if (saved_err >= 0) ::close(saved_err);
    return 0;
  } catch (const Interrupted&) {
    fs::remove_all(tmp, ec);
    to_console(fmt::format("[sweep] job {} interrupted: no result kept", job.id));
    if (saved_err >= 0) ::close(saved_err);
    throw;
  } catch (const std::exception& e) {
    fail(e.what());
    if (saved_err >= 0) ::close(saved_err);
    return 1;
  }
}

}  // namespace adequa::sweep
