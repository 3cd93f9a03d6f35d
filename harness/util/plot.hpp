#pragma once
// Plots are drawn by matplotlib scripts in scripts/plots/<name>.py, each reading one JSON file
// and writing one PNG. run_plot writes the data, runs the script and renames the PNG into place,
// so a failed plot leaves no file. Returns false (with a message on stderr) when python3 or
// matplotlib is missing; plotting never fails a run.
#include <filesystem>
#include <string>

#include "harness/util/json.hpp"

namespace adequa {

// The source tree (scripts/, presets, data files): $ADEQUA_HOME, else the tree this binary was
// built from.
std::filesystem::path source_dir();

bool run_plot(const std::string& script, const json& data, const std::filesystem::path& png);

}  // namespace adequa
