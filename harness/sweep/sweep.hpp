#pragma once
// `adequa sweep` (issue 19): a study as a grid of jobs — algorithm × dataset × mapping × platform
// under one run protocol — run on this machine or as a Slurm job array, and merged back.
//
// The sweep file (adequa.sweep/1, JSON; README "Sweeps") names the axes; load_sweep() checks it
// strictly (an unknown key, an empty grid, a mapping that is not valid for its algorithm, an
// output folder that is a file: InputError naming the key) and expands it into jobs. A job's id
// is the content hash (FNV-1a 64, harness/util/hash.hpp) of everything that decides its result:
// the algorithm and its options, the graph's, preset's, dataset's and platform's hashes, the
// mapping's assignment, the protocol and the profile flag — never a path, so a moved output
// folder or dataset keeps its ids. The source commit is not part of the id (each result records
// the commit it ran with in its manifest): a new commit does not invalidate finished work.
//
// Output folder layout (OUT):
//   plan.json, jobs.jsonl      the expanded grid (one job per line, in index order)
//   platforms/<hash>.json      every platform, frozen at plan time (a "default" platform is this
//                              machine's, resolved once, so every node runs the same file)
//   data/<hash>/               datasets the sweep renders (rendered once, by the first job that
//                              needs it, under a lock on data/<hash>.lock)
//   jobs/<id>/                 a complete result: the session's files and job.json. Written as
//                              jobs/.<id>.tmp.<host>.<pid>/ and renamed into place, so a job
//                              killed mid-run leaves only a temporary folder collect ignores
//   failed/<id>.json           why a job failed (removed when it later completes)
//   logs/<id>.log              each job's output; logs/slurm-<array>_<task>.out under Slurm
//   slurm/submit-NNN.{sh,jobs} each submission's script and its frozen list of job ids;
//                              slurm/submissions.jsonl records the Slurm job ids
//   collect/                   results.csv, results.json, collect.json, validate/, figures/
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::sweep {

struct Job {
  std::string id;
  std::size_t index = 0;
  json axes;   // the job's coordinates, as labels: algorithm, preset, extractor, compat, dataset, seed, mapping, platform, profile
  json spec;   // what the task runs: paths, the assignment, the protocol (see sweep.cpp: expand)
  int cores = 1;  // cores the job owns: 1 per cpu unit and accelerator it uses, the threads of each cpu_pool
  json line() const;  // its jobs.jsonl line
  static Job from_line(const json& j, const std::string& where);
};

struct Sweep {
  std::filesystem::path file;  // the sweep file (absolute)
  std::filesystem::path out;   // the output folder (absolute)
  std::string name;
  json doc;                    // the file as read
  std::vector<Job> jobs;       // in index order
  std::size_t excluded = 0;    // jobs removed by "exclude"
  std::size_t duplicates = 0;  // jobs whose inputs equalled an earlier one's (same id)
};

// Reads, checks and expands FILE; `out` overrides the file's "output". Writes nothing except
// the frozen platform files (OUT/platforms/), which the job specs name.
Sweep load_sweep(const std::filesystem::path& file, const std::optional<std::filesystem::path>& out = std::nullopt);

// ---- results on disk ------------------------------------------------------------------------

std::filesystem::path job_dir(const std::filesystem::path& out, const std::string& id);
// jobs/<id>/job.json exists and says complete.
bool job_complete(const std::filesystem::path& out, const std::string& id);
// The ids with a complete result (one directory listing of OUT/jobs, for large grids).
std::vector<std::string> complete_ids(const std::filesystem::path& out);

// ---- plan -----------------------------------------------------------------------------------

struct Estimate {
  double job_s = 0;     // Σ estimated wall seconds of the pending jobs that have an estimate
  double core_s = 0;    // Σ wall × cores
  std::size_t known = 0, unknown = 0;  // pending jobs with and without an estimate
  std::size_t basis = 0;                // complete results the estimate came from
};

struct PlanSummary {
  std::size_t total = 0, complete = 0, pending = 0;
  std::vector<std::size_t> pending_index;  // indices of the jobs without a complete result
  Estimate estimate;
  json to_json() const;
};

// Writes OUT/jobs.jsonl and OUT/plan.json; returns the counts and the estimate (from earlier
// complete results of the same algorithm, dataset and profile flag: wall seconds per frame).
PlanSummary write_plan(const Sweep& s);
// "3 jobs: 1 complete (skipped), 2 to run; estimated CPU time ..." lines.
std::string plan_text(const Sweep& s, const PlanSummary& p);

// Reads OUT/jobs.jsonl (what the tasks run).
std::vector<Job> read_jobs(const std::filesystem::path& out);

// ---- running jobs ---------------------------------------------------------------------------

// Runs one job into OUT/jobs/<id>/ (temporary folder, then rename). Returns 0 when the job is
// complete (now or before), 1 when it failed (OUT/failed/<id>.json written). Interrupted
// (SIGINT/SIGTERM) removes the temporary folder and is rethrown. With log, the process's
// stdout and stderr go to OUT/logs/<id>.log from here on, and one line per outcome still goes to
// the original stderr unless `quiet_console` (`sweep run` prints its own progress lines).
int run_job(const std::filesystem::path& out, const Job& job, bool log, bool quiet_console = false);

struct LocalOptions {
  int parallel = 1;          // -j: jobs at once
  int cores = 0;             // cores the jobs may own at once (0: this machine's)
  std::filesystem::path program;  // the adequa binary ("" = this process's executable)
  std::string sweep_file;    // passed to the tasks
  bool quiet = false;
};
struct LocalResult {
  std::size_t done = 0, failed = 0, skipped = 0;
  bool interrupted = false;
};
// `adequa sweep run`: every pending job, each as a child `adequa sweep task FILE --job ID`,
// at most `parallel` at once and never more cores owned than `cores` (a job that needs more
// than all of them runs alone); progress lines on stderr.
LocalResult run_local(const Sweep& s, const PlanSummary& plan, const LocalOptions& o);

// ---- Slurm ----------------------------------------------------------------------------------

struct SlurmOptions {
  std::string partition, time;
  int cpus_per_task = 0;   // 0: the most cores any pending job owns
  int max_parallel = 0;    // 0: no limit (%K left out)
  bool dry_run = false;
  std::filesystem::path program;  // "" = this process's executable
  std::string sbatch = "sbatch";
};
struct Submission {
  std::string script_text;
  std::filesystem::path script, list;
  std::size_t tasks = 0;
  std::string slurm_job_id;  // "" on a dry run
};
// Writes slurm/submit-NNN.sh and .jobs for the jobs without a complete result and submits the
// script (sbatch --parsable), recording the job id in slurm/submissions.jsonl. InputError (exit
// 2) when sbatch is not on the PATH (unless dry_run), when nothing is left to run is not an error
// (tasks = 0).
Submission submit_slurm(const Sweep& s, const PlanSummary& plan, const SlurmOptions& o);
// The sbatch script (also what --dry-run prints).
std::string sbatch_script(const Sweep& s, const std::filesystem::path& list, std::size_t tasks, int cpus, const SlurmOptions& o,
                          const std::filesystem::path& program);
// `sweep status`: result folders, and the recorded submissions' tasks by squeue/sacct when on the PATH.
json status(const Sweep& s);
std::string status_text(const json& st);
// `sweep cancel`: scancel of every recorded submission; returns the ids cancelled.
std::vector<std::string> cancel(const Sweep& s);

// True when `prog` is an executable on the PATH.
bool on_path(const std::string& prog);

// ---- collect --------------------------------------------------------------------------------

struct CollectOptions {
  bool plots = true;
  bool validate = true;  // the validation summary per group of jobs that differ only by mapping
};
struct CollectResult {
  std::size_t complete = 0, failed = 0, missing = 0, rows = 0;
  json summary;  // collect.json
};
// Merges every complete result into OUT/collect/results.csv and results.json (one row per job ×
// block × statistic, the job's axes as columns), writes collect.json (missing and failed jobs
// with their logs), the validation summary and the plots per axis.
CollectResult collect(const Sweep& s, const CollectOptions& o);

// The long-format columns, in order.
const std::vector<std::string>& result_columns();

}  // namespace adequa::sweep
