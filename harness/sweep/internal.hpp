#pragma once
// Shared between the parts of harness/sweep: how a job's algorithm is built, how a dataset is
// rendered, small file helpers.
#include <filesystem>
#include <memory>
#include <string>

#include "harness/exec/algorithm.hpp"
#include "harness/util/json.hpp"

namespace adequa::sweep {

// The algorithm of a job spec (its "algorithm" or "graph", preset, compat, extractor) on
// dataset_folder ("" = none).
std::unique_ptr<Algorithm> make_algorithm(const json& spec, const std::string& dataset_folder);

// Renders the dataset of a job spec's {"render": {...}, "folder": DIR} once: under a lock on
// DIR.lock, skipped when DIR/meta.json is there.
void ensure_rendered(const json& dataset);

// This host's short name.
std::string host_name();
// UTC now, ISO 8601.
std::string utc_now();
// This process's executable.
std::filesystem::path self_exe();

// Lines of a text file (no trailing empty line); InputError naming it when unreadable.
std::vector<std::string> read_lines(const std::filesystem::path& p);

}  // namespace adequa::sweep
