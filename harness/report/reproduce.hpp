#pragma once
// harness/report — the paper's study redone from one command: profile (callgrind, Table I), run
// each mapping (single-core, multi-core, CPU+accelerator, the partitioner's), and print Tables
// IV–VII, predicted versus measured, Fig. 7, the growth plot, CPU load per core (sampled beside
// the records, cpu_load.hpp) and power, from the run records; every invocation into a results
// folder is logged (reproduce_log.hpp). Algorithms are run by registry name; what runs and how tables are laid out is data
// (a plan file, harness/report/plan.hpp, and profiles/paper/), so nothing here knows any SLAM.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "harness/model/platform.hpp"
#include "harness/report/plan.hpp"
#include "harness/report/records.hpp"
#include "harness/util/json.hpp"

namespace adequa::report {

struct ReproduceOptions {
  std::filesystem::path plan_file;  // "" = <source>/scenarios/reproduce.json
  std::string scenario = "local";   // a platform: "local" (calibrated here), a name in scenarios/, or a file
  std::filesystem::path out;        // "" = results/<scenario>
  std::filesystem::path data;       // rendered datasets ("" = <out>/data)
  bool quick = false;               // the plan's quick protocol (2 runs x 100 frames)
  std::optional<int> runs;
  std::optional<std::int64_t> frames, warmup;
  bool resume = false;              // keep complete results in out, continue interrupted ones
  std::vector<std::string> only;    // study ids ("" = all)
  std::map<std::string, std::string> datasets;  // study id -> dataset folder
  bool profile = true;              // run callgrind (Table I)
  bool validate = true;             // run `adequa validate` for the studies whose plan asks for it
  std::string valgrind;             // "" = on PATH
  std::filesystem::path program;    // the adequa binary profiled under callgrind ("" = this one)
  bool progress = true;
  std::string command_line;         // recorded in report.md
};

struct ReproduceResult {
  std::filesystem::path out, report;
  json summary;  // "adequa.reproduce/1" (also out/reproduce.json)
  bool interrupted = false;
  // Mappings whose runs broke their study's accuracy gate ("hoofr/cpu: KITTI t_err % = 49.3 > 1")
  // and steps that failed: `adequa reproduce` exits 1 naming them, after writing the report.
  std::vector<std::string> invalid, failed;
};

// Runs the whole pipeline. Every step's output is complete or absent; after SIGINT/SIGTERM the
// report is still written from what completed (the interrupted run marked partial) and then
// Interrupted is thrown. With resume, complete steps are kept and interrupted runs continue.
ReproduceResult reproduce(const ReproduceOptions& o);

// Only the report, from the folders an earlier `reproduce` left in out (used after a run and by
// tests that build folders by hand).
ReproduceResult write_report(const Plan& plan, const Platform& platform, const std::filesystem::path& out, const json& context);

// `adequa reproduce --paper`: the paper's tables from profiles/paper/ with every percentage
// recomputed and disagreements flagged, and the partitioner's decisions on the paper's two
// platforms; written to out (report.md, tables, mappings).
ReproduceResult reproduce_paper(const std::filesystem::path& plan_file, const std::filesystem::path& out);

// The platform named by --scenario (see ReproduceOptions::scenario); `calibrated_into`: where a
// calibration of this machine is saved (and read back on --resume).
Platform resolve_scenario(const std::string& scenario, const std::filesystem::path& calibrated_into, bool reuse, std::string* source);

// Least-squares slope of y on x (for the growth discussion); NaN with fewer than 2 points.
double slope(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace adequa::report
