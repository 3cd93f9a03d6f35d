#pragma once
// Reading what `adequa run` (run_session) wrote into a results folder: summary.json's run
// statuses and records.csv's rows, and the figures the tables print, computed from the rows of
// complete runs only. A partial run (records.partial.csv, status "partial") and a failed mapping
// are reported, never averaged in. Every figure carries its source (folder, file, runs, blocks).
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::report {

struct RecordRow {
  int run = 0;
  std::int64_t frame = 0;
  std::string block, unit;
  std::int64_t start_ns = 0, end_ns = 0;
  double ms() const { return double(end_ns - start_ns) * 1e-6; }
  bool transfer() const { return block.rfind("xfer:", 0) == 0; }
};

// Parses records.csv text (header run,frame,block,unit,start_ns,end_ns[,bytes,device_ns]);
// InputError with the line number on a malformed row.
std::vector<RecordRow> parse_records(const std::string& text, const std::string& where);

struct RunStatus {
  int run = 0;
  std::string status;  // complete | partial
  std::int64_t frames_done = 0, frames_planned = 0;
};

// One mapping's results folder.
struct RunFolder {
  std::filesystem::path dir;
  std::string rel;      // dir relative to the report folder (for sources)
  std::string mode;
  // "complete" (every requested run complete), "interrupted" (some runs partial or missing),
  // "failed" (the mapping could not run: reason), "not available" (no such mapping: reason),
  // "missing" (nothing there).
  std::string status, reason;
  json summary;
  std::vector<RunStatus> runs;
  std::vector<int> complete_runs;
  int runs_requested = 0;
  std::int64_t frames = 0;
  std::vector<RecordRow> rows;  // complete runs only
  std::map<std::string, std::string> block_unit;

  bool usable() const { return !complete_runs.empty(); }
};

// Reads dir/summary.json and dir/records.csv (rows of runs not marked complete are dropped and
// counted in `reason`); dir/status.json (written by the pipeline) marks failed or unavailable
// mappings.
RunFolder read_run_folder(const std::filesystem::path& dir, const std::string& mode, const std::filesystem::path& report_root);
// What the pipeline writes when a mapping cannot run or fails: {"format": "adequa.run-status/1"}.
void write_run_status(const std::filesystem::path& dir, const std::string& status, const std::string& reason);

// A measured table cell: the time per frame of a set of blocks (summed), the mean over complete
// runs of each run's mean (the paper: "mean of 20 runs"), with the spread over runs (std, n =
// runs) and over frames (p5, p95).
struct Cell {
  bool available = false;
  std::string why;  // when not available
  double mean = 0, std = 0, p5 = 0, p95 = 0;
  double ci95 = 0;                  // half-width of the 95 % confidence interval of the mean over run means (Student's t); NaN for n < 2
  int n_runs = 0;
  std::int64_t frames = 0;          // frames over all counted runs
  std::vector<double> per_run;      // each run's mean ms per frame
  json source = json::object();     // {"records", "runs", "blocks", "per_run_ms"}
  json to_json() const;
};

// Blocks' time per frame (ms): per run, Σ over blocks of (Σ block time / frames of the run).
Cell block_time_cell(const RunFolder& f, const std::vector<std::string>& blocks);
// Whole-frame time: per frame Σ of every block and transfer (the sync model's latency).
Cell frame_time_cell(const RunFolder& f);
// Per invocation (not per frame) mean of one block, over the runs' invocations.
Cell block_invocation_cell(const RunFolder& f, const std::string& block);

// acceleration % = (1 − t_accel / t_base) × 100 (paper-tables.md).
double acceleration_pct(double t_accel, double t_base);

// Mean of the run means, sample std of the run means.
std::pair<double, double> mean_std(const std::vector<double>& xs);

}  // namespace adequa::report
