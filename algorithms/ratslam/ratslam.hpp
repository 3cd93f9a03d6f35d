#pragma once
// algorithms/ratslam: RatSLAM (ratslam.md) as the dataflow graph FB1–FB5 + VO of the seed paper —
// one class per neural module (no I/O), Block wrappers for the harness, presets and the Algorithm.
#include "algorithms/ratslam/algorithm.hpp"
#include "algorithms/ratslam/alignment.hpp"
#include "algorithms/ratslam/blocks.hpp"
#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/params.hpp"
#include "algorithms/ratslam/pose_cells.hpp"
#include "algorithms/ratslam/visual_odometry.hpp"
