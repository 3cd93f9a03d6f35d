#pragma once
// Accuracy beside every timing (issue 17): the study's gates read from a mapping's summary.json.
// A mapping that breaks a gate is INVALID: its folder keeps its files, but it enters no table,
// figure, model or conclusion, and `adequa reproduce` exits non-zero naming it.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "harness/report/plan.hpp"
#include "harness/report/records.hpp"

namespace adequa::report {

struct AccuracyCheck {
  bool checked = false;  // the study has gates and the folder a summary to read them from
  bool valid = true;
  std::vector<std::string> labels;     // per gate
  std::vector<json> values;            // per gate: the number, or null when missing
  std::vector<std::string> failures;   // "KITTI t_err % = 49.30 > 1"
  std::string text() const;            // "KITTI t_err % 0.16, false loop closures 0" (+ " — INVALID: ...")
  json to_json() const;
};

// The value at a key path ("metrics.kitti_t_err_percent") of a summary, or null.
json metric_at(const json& summary, const std::string& path);
AccuracyCheck check_accuracy(const json& summary, const Study& st);

// read_run_folder, then the gates: an INVALID folder has status "INVALID", the failures as its
// reason, and no complete runs or rows (nothing of it can be averaged).
RunFolder read_study_folder(const std::filesystem::path& dir, const std::string& mode, const std::filesystem::path& root, const Study& st,
                            AccuracyCheck* check = nullptr);

// Mappings of one algorithm run the same algorithm: notes for every gate metric of a mapping that
// differs from the first mapping's by more than the study's tolerance.
std::vector<std::string> accuracy_disagreements(const std::map<std::string, AccuracyCheck>& by_mode, const Study& st);

}  // namespace adequa::report
