#pragma once
// One measured session: an Algorithm run under a Mapping with the standard observers, writing
// results/<name>/ — records.csv, summary.json, trace.json, profile.json (the measured times as a
// Profile), mapping.json and graph.json — every file atomically. Used by `adequa run` and by the
// commands that run algorithms on the user's behalf (profile, reproduce).
//
// Crash safety (issue 23): the folder is locked (FolderLock) for the session; manifest.json,
// written before the first run, records the inputs' fingerprint; each complete run is committed
// as runs/run-NNNN/ (records.csv, trace.json, run.json), written under a temporary name and
// renamed into place, so after SIGKILL at any instant the folder holds exactly the committed
// runs 0..k-1. records.csv and summary.json are derived from the committed runs (rewritten
// atomically after each commit); --resume continues from runs/.
#include <filesystem>
#include <string>
#include <vector>

#include "harness/exec/algorithm.hpp"
#include "harness/exec/executor.hpp"

namespace adequa {

struct SessionOptions {
  ExecOptions exec;
  std::filesystem::path out;     // results folder (created)
  std::string name;              // what ran, for summary.json ("ratslam", a graph file...)
  std::string mode;              // cpu | multicore | accel | mapping file path
  bool trace = true;             // write trace.json
  std::vector<Observer*> extra;  // more observers (callgrind toggle, power sampling...)
  json inputs = json::object();  // provenance for summary.json (algorithm, graph, preset, dataset, platform, mapping)
  json options = json::object(); // algorithm options that decide results (compat, extractor, a study's options)
  // Continue an interrupted session in `out`: the runs committed there are kept (records,
  // statistics, trace) and the remaining ones run. Every input of the fingerprint must be the
  // same as in the folder's manifest.json (InputError naming the one that differs), unless
  // force_resume, which accepts the differences and lists them under "forced_resume".
  bool resume = false;
  bool force_resume = false;
  // Write into a non-empty folder that no Adequa command wrote (otherwise refused).
  bool force = false;
};

// What decides a session's results, one entry per input: {"label", "source"?, "hash" | "value"}:
// the graph (its resolved JSON), platform (resolved JSON), mapping (assignment and split),
// algorithm, preset (file bytes, or its name), dataset (folder_manifest_hash), algorithm
// options, the protocol (runs, frames, warmup, model, and depth under the async model) and the
// source commit. `eo` is the protocol as run (frames clamped to the dataset).
json session_fingerprint(const Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& o,
                         const ExecOptions& eo);
// The inputs whose hash or value differ (an entry present on one side only differs too), each
// with a description "(SOURCE: hash X now, Y in WHERE)"; sources alone (a file's path) do not count.
struct InputDifference {
  std::string key, label, detail;
};
std::vector<InputDifference> fingerprint_differences(const json& recorded, const json& now, const std::string& where);
// "--resume: the graph differs from the run being resumed (...)", one line for all differences.
std::string resume_refusal(const std::vector<InputDifference>& diffs);
// The fingerprint recorded in a results folder (manifest.json, else summary.json); null when none.
json recorded_fingerprint(const std::filesystem::path& dir, std::string* where = nullptr);

// Runs and returns summary.json's content. An interrupted session still writes every file,
// with the interrupted run marked "partial", and then throws Interrupted.
json run_session(Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& opts);

// The mapping for --mode: cpu, multicore (harness/model/mapping.hpp) or accel (the algorithm's).
Mapping mapping_for_mode(const std::string& mode, const Algorithm& algo, const Platform& platform);

}  // namespace adequa
