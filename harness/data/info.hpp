#pragma once
// What a dataset folder holds (`adequa dataset info`): kind, frames, image sizes, timing,
// calibration, odometry, ground truth and its path length, and the rendered-dataset metadata.
#include <string>

#include "harness/data/dataset.hpp"

namespace adequa {

json dataset_info(const Dataset& ds);
std::string format_dataset_info(const json& info);

}  // namespace adequa
