#pragma once
// One measured session: an Algorithm run under a Mapping with the standard observers, writing
// results/<name>/ — records.csv, summary.json, trace.json, profile.json (the measured times as a
// Profile), mapping.json and graph.json — every file atomically. Used by `adequa run` and by the
// commands that run algorithms on the user's behalf (profile, reproduce).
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
  json inputs = json::object();  // provenance for summary.json (dataset, preset, command)
  // Continue an interrupted session in `out`: the runs completed there are kept (records,
  // statistics, trace) and the remaining ones run. The name, mode, model, frames and warm-up
  // must match the earlier summary.json.
  bool resume = false;
};

// Runs and returns summary.json's content. An interrupted session still writes every file,
// with the interrupted run marked "partial", and then throws Interrupted.
json run_session(Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& opts);

// The mapping for --mode: cpu, multicore (harness/model/mapping.hpp) or accel (the algorithm's).
Mapping mapping_for_mode(const std::string& mode, const Algorithm& algo, const Platform& platform);

}  // namespace adequa
