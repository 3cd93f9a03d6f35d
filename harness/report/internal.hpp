#pragma once
// Shared between the pipeline (reproduce.cpp) and the report writer (report.cpp): block times
// measured by the mapping sessions of one study, as a Profile the partitioner reads.
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "harness/model/profile.hpp"
#include "harness/report/plan.hpp"
#include "harness/report/records.hpp"

namespace adequa::report {

struct MeasuredProfile {
  Profile profile;
  std::vector<std::string> used;  // folders the times came from ("ratslam/cpu runs 0 1")
};

// Per block and unit kind the mean time per invocation from the records of the study's cpu,
// multicore and accel folders (the first one measuring a kind wins), activation = invocations /
// frames, callgrind events from <study>/profile when complete. `fit_runs_only`: use only the
// first half of each folder's complete runs (the rest are kept to check predictions against).
MeasuredProfile measured_profile(const std::filesystem::path& study_dir, const std::vector<std::string>& modes,
                                 const std::filesystem::path& report_root, bool fit_runs_only = false, const Study* study = nullptr);
// (With a study, a mapping that breaks the study's accuracy gates feeds nothing: accuracy.hpp.)

// The complete runs of f split for prediction checks: the first ceil(n/2) fit, the others check
// (all of them when there is a single run).
std::vector<int> fit_runs(const RunFolder& f);
std::vector<int> check_runs(const RunFolder& f);
RunFolder subset(const RunFolder& f, const std::vector<int>& runs);

}  // namespace adequa::report
