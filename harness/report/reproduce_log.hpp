#pragma once
// How a results folder was made across resumes: out/reproduce_log.json
// (`adequa.reproduce-log/1`) keeps one entry per `adequa reproduce` invocation into the folder —
// command line, start and end (UTC), protocol, each step with what it ran and what it kept from
// earlier, and whether it completed, was interrupted or failed. Rewritten atomically after every
// step, so an invocation killed outright stays in the log as "running" (never finished).
#include <filesystem>
#include <map>
#include <string>

#include "harness/util/json.hpp"

namespace adequa::report {

// The log in `out` ({"format": ..., "invocations": []} when there is none yet); InputError naming
// the file when it is not a reproduce log.
json load_reproduce_log(const std::filesystem::path& out);

class ReproduceLog {
 public:
  // Loads out/reproduce_log.json and appends this invocation (status "running"), written at once.
  ReproduceLog(std::filesystem::path out, const json& invocation);
  // A finished step: {"step", "status", "wall_s", "action": "ran" | "reused", ...}.
  void step(const json& s);
  // status: "complete" | "interrupted" | "failed" (with the reason).
  void finish(const std::string& status, const std::string& reason = "");
  const json& log() const { return log_; }
  int index() const { return index_; }

 private:
  void write();
  std::filesystem::path file_;
  json log_;
  int index_ = 0;  // 1-based number of this invocation
  double t0_;      // steady clock, s
};

// Which invocations made what is in the folder now: an invocation without --resume and without
// --only redid every step, so the ones before it are superseded. Returns the index (0-based into
// invocations) of the first invocation that still counts.
std::size_t first_current_invocation(const json& log);

// The wall time of the steps whose results are in the folder now: for each step, the invocation
// that last ran it, plus the earlier attempts it continued (a resumed step keeps their runs); a
// step run again from scratch drops what ran before. Per study ("ratslam: cpu" → ratslam) too.
struct ResultsTime {
  double total_s = 0;
  std::map<std::string, double> per_study_s;
};
ResultsTime results_time(const json& log);

// The "How this was made" part of report.md for a log: the commands, a table of invocations
// (started, ended, wall time, status, what ran, what was reused), the total wall time, and the
// steps of each invocation.
std::string log_markdown(const json& log);

// "2026-12-13T12:48:12Z"
std::string utc_timestamp();
// "45 s", "12 min 05 s", "3 h 07 min"
std::string human_duration(double seconds);

}  // namespace adequa::report
