#pragma once
// A reproduction plan (`adequa.reproduce-plan/1`, e.g. scenarios/reproduce.json): which
// algorithms run (by registry name), with which preset and dataset, which mappings, how each of
// the paper's tables is laid out (rows = blocks or sums of blocks, columns = mappings) and where
// the paper's published values are (profiles/paper/). The report code reads only this data, so it
// knows nothing of any particular algorithm.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::report {

// A dataset rendered by the synthetic world generator when the user gives none.
struct SynthDataset {
  std::string kind;  // "panoramic" | "stereo"
  int laps = 1;
  std::uint64_t seed = 1;
  int extra_frames = 0;  // rendered beyond warm-up + measured frames
};

// Per-frame counts an algorithm writes after a run, for the growth plot (x axis): the entries of
// `array` in the JSON file `file` of the run folder, each with a frame (`frame_key`); the count
// at frame f is 1 + the largest `count_key` among entries with frame <= f (ids are allocated in
// order), or the number of such entries when count_key is empty.
struct GrowthSpec {
  std::string file, array, frame_key, count_key, label;
  std::string mode = "cpu";  // which mapping's records to plot
};

// Table I: our groups next to the paper's (paper group name and its three shares, %).
struct PaperTable1Row {
  std::string group, paper_group;
  double cpu = 0, reads = 0, writes = 0;
};

// An accuracy gate of a study (issue 17): a mapping whose runs break one is INVALID. `metric` is
// a key path into the run's summary.json ("metrics.kitti_t_err_percent", "map_error_m"); the
// gate holds when the value is at most `max`, or at most the value of `max_of` (another key path,
// "the map must beat dead reckoning"), times `factor`, plus `slack`. A missing metric breaks the gate when
// `required`. An entry with neither bound is only shown (e.g. the number of KITTI segments).
struct AccuracyGate {
  std::string metric, label;
  std::optional<double> max;
  std::string max_of;
  double factor = 1, slack = 0;  // max_of: value <= factor x limit + slack
  bool required = true;
};

// `adequa validate` inside a reproduction (issue 17, item 2): the out-of-sample test of the
// partitioner over the study's mapping space, at its own (reduced) protocol.
struct ValidateSpec {
  int runs = 3, quick_runs = 2;
  std::int64_t frames = 100, quick_frames = 30, warmup = 5, quick_warmup = 2;
  int max_mappings = 32, quick_max_mappings = 8;
};

struct Study {
  std::string id, algorithm, preset, title;
  std::optional<SynthDataset> synth;   // default dataset
  std::string dataset;                 // default dataset path (when not synthetic)
  json options = json::object();       // AlgorithmOptions::extra
  std::vector<std::string> modes;      // cpu, multicore, accel, partitioned
  int profile_frames = 40, profile_quick_frames = 10, profile_warmup = 2;
  bool profile = true;
  std::string partition_model = "sync", partition_objective = "latency";
  std::optional<GrowthSpec> growth;
  std::vector<PaperTable1Row> table1_paper;
  std::string table1_source;           // "Table I (i7 @ 1.8 GHz)"
  std::vector<AccuracyGate> accuracy;  // gates; every gate's metric is shown beside the timings
  std::optional<ValidateSpec> validate;  // run `adequa validate` on the study's algorithm and dataset
  // Mappings run the same algorithm, so their accuracy must agree: a metric of one mapping more
  // than this relative amount (plus accuracy_agree_abs) from the cpu mapping's is flagged.
  double accuracy_agree_rel = 0.05, accuracy_agree_abs = 1e-6;
};

struct TableColumn {
  std::string mode, paper_kind, label;
};
// acceleration % = (1 − t_of / t_vs) × 100 (paper-tables.md, Tables IV–VII).
struct AccelColumn {
  std::string of, vs, label;
  bool printed_from_profile = false;        // the paper profile's acceleration_pct_printed
  std::map<std::string, double> printed;    // or per paper block, from the plan
};
struct TableRowSpec {
  std::string label, group, paper_block;  // paper_block "" = no counterpart in the paper
  std::vector<std::string> blocks;        // our blocks summed into this row
};
struct TableSpec {
  std::string id, title, study, paper_profile, paper_platform, note;
  // false for a table of another platform (the paper's Jetson TX1): this machine's cells are not
  // put beside its values; the partitioner's predictions for that platform are in the report's
  // "the partitioner on the paper's platforms" section.
  bool measured_here = true;
  std::vector<TableColumn> columns;
  std::vector<AccelColumn> accels;
  std::vector<TableRowSpec> rows;
};

// The partitioner on the paper's own platforms (`reproduce --paper`).
struct PaperPartition {
  std::string name, graph, profile, platform, paper_mapping;
  std::vector<std::string> models = {"sync"};
};

struct Protocol {
  int runs = 20, quick_runs = 2;
  std::int64_t frames = 1000, quick_frames = 100, warmup = 10, quick_warmup = 2;
};

struct Plan {
  std::filesystem::path file;  // where it was read (relative paths resolve against base)
  std::filesystem::path base;  // the source tree
  Protocol protocol;
  std::vector<Study> studies;
  std::vector<TableSpec> tables;
  std::vector<PaperPartition> paper_partitions;

  const Study& study(const std::string& id) const;  // InputError naming the plan
  std::filesystem::path resolve(const std::string& p) const;
};

// Reads and checks a plan (InputError naming the key); relative paths resolve against `base`.
Plan load_plan(const std::filesystem::path& file, const std::filesystem::path& base);
Plan plan_from_json(const json& j, const std::string& where, const std::filesystem::path& base);

}  // namespace adequa::report
