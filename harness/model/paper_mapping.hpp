#pragma once
// The paper's mappings, defined once, as data (issue 17): profiles/paper/<algorithm>-paper.mapping.json
// assigns the *executable* graph's blocks to the units of the paper's platforms (cpu0, pool0,
// gpu0), and says what kind each unit is ("unit_kinds") and which executable blocks each block of
// the paper's own graph stands for ("paper_blocks"). From that one file:
//   * `--mode accel` (and reproduce's accel column) runs it on any platform, each unit replaced by
//     the platform's first unit of the same kind (retarget_by_kind);
//   * the partitioner's predictions on the paper's platforms read it on the paper's graph
//     (to_paper_graph), whose blocks group the executable ones (Extraction = both extractors).
#include <filesystem>
#include <optional>
#include <string>

#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"

namespace adequa {

// The unit kind "accelerator" matches the first opencl or cuda unit.
inline constexpr const char* kAcceleratorKind = "accelerator";

// profiles/paper/<algorithm>-paper.mapping.json of the source tree.
std::filesystem::path paper_mapping_file(const std::string& algorithm);

// The mapping on `target`: every block of g gets the target's first unit of the kind its unit has
// in the file. Entries for blocks g does not have (a build without visual odometry has no VO) are
// skipped; a block of g the file does not assign, a kind the target lacks or a block without an
// implementation of that kind is an InputError naming the file and block. nullopt when the target
// has no accelerator and the mapping needs one (the accel mode is then "not available").
std::optional<Mapping> retarget_by_kind(const Mapping& m, const Graph& g, const Platform& target, const std::string& where);

// The same mapping on the paper's graph: each paper block's unit is the unit of the executable
// blocks it stands for (all of them must share one unit).
Mapping to_paper_graph(const Mapping& m, const Graph& paper_graph, const std::string& where);

// Loads paper_mapping_file(algorithm) and retargets it to (g, target).
std::optional<Mapping> paper_accel_mapping(const std::string& algorithm, const Graph& g, const Platform& target);

}  // namespace adequa
