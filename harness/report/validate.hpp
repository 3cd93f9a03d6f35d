#pragma once
// `adequa validate` (issue 17, item 2): the out-of-sample test of the partitioner's claim. The model
// is fitted only on what a user has before choosing (the single-kind mappings all-cpu, all-pool,
// all-accelerator, or a callgrind-estimated profile); then every feasible mapping of the
// algorithm's graph over the platform (sampled evenly when there are too many) is predicted by the
// model and measured by run_session, and the report compares the two: per mapping error, MAPE,
// Spearman and Kendall rank correlation, the partitioner's regret, whether its predicted optimum is
// inside the measured optimum's 95 % CI. Every figure names the run folder it came from.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "harness/exec/algorithm.hpp"
#include "harness/exec/executor.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"
#include "harness/util/json.hpp"

namespace adequa::report {

// ---- statistics (tested against hand-computed values) ----------------------------------------

// Ranks 1..n, ties get the mean of the ranks they span.
std::vector<double> average_ranks(const std::vector<double>& xs);
// Spearman's rho: Pearson's correlation of the average ranks. NaN for n < 2 or a constant side.
double spearman_rho(const std::vector<double>& x, const std::vector<double>& y);
// Kendall's tau-b: (concordant − discordant) / sqrt((n0 − n1)(n0 − n2)), ties handled. NaN for
// n < 2 or a constant side.
double kendall_tau_b(const std::vector<double>& x, const std::vector<double>& y);
// Mean absolute percentage error of predicted against measured, in %: mean |p − m| / m × 100.
// Pairs with m <= 0 are skipped; NaN when none is left.
double mape_pct(const std::vector<double>& predicted, const std::vector<double>& measured);
// measured time of the chosen mapping / the best measured time − 1 (0: the choice was the best).
double regret(double chosen_measured, double best_measured);

// ---- mapping space ---------------------------------------------------------------------------

// The units each block may run on: every unit of the platform whose kind the block implements and
// that `allowed(block, unit)` accepts (the fitted model has a time for it); io blocks are pinned
// to the first cpu unit. InputError names a block with no candidate.
using UnitFilter = std::function<bool(const std::string& block, const std::string& unit)>;
std::vector<std::vector<std::string>> candidate_units(const Graph& g, const Platform& p, const UnitFilter& allowed = {});
// Number of feasible mappings (the product of the candidates), saturating at UINT64_MAX.
std::uint64_t count_mappings(const std::vector<std::vector<std::string>>& cand);
// The mapping of index i (mixed radix over the candidates, block order of the graph).
Mapping mapping_at(const Graph& g, const std::vector<std::vector<std::string>>& cand, std::uint64_t i);
// Indices of `k` mappings among `total`, evenly: one drawn (seeded) in each of k equal strata;
// all of them when total <= k. Sorted, distinct, deterministic for a seed.
std::vector<std::uint64_t> sample_indices(std::uint64_t total, std::uint64_t k, std::uint64_t seed);

// ---- the command -----------------------------------------------------------------------------

struct ValidateOptions {
  std::string algorithm;                                   // registry name, for records
  std::function<std::unique_ptr<Algorithm>()> make;        // a fresh algorithm per session
  Platform platform;
  std::string platform_source;
  ExecOptions exec;                                        // runs, frames, warmup, model
  int max_mappings = 48;
  std::uint64_t seed = 1;
  std::filesystem::path out;
  std::filesystem::path profile_from;  // "" = fit on the single-kind runs; else a profile file (callgrind estimate)
  bool resume = false;                 // keep mapping folders that are complete with the same mapping and protocol
  bool progress = true;
  json inputs = json::object();        // provenance (dataset, preset)
  std::string command_line;
};

struct ValidateResult {
  std::filesystem::path out, report;
  json summary;  // validate.json
  bool interrupted = false;
  int failed = 0;
};

// Runs the whole validation into o.out (mappings/m-NNN/ per mapping, validate.md/.json/.csv,
// figures/). After SIGINT/SIGTERM the report is written from the completed mappings and
// Interrupted is thrown.
ValidateResult validate(const ValidateOptions& o);

// The report alone, from the folders a validation left in out (validate.json's "plan" part):
// used by validate() and by tests that write fake folders.
ValidateResult write_validate_report(const std::filesystem::path& out, const json& plan);

}  // namespace adequa::report
