#pragma once
// Attribution of callgrind costs to functional blocks, the Profile it yields, Table I, and the
// merging of profiles. Two attributions:
//  - by parts (our own runs): every part whose trigger is "Client Request: block:<id>" holds one
//    invocation of block <id> (harness/exec/callgrind_toggle.hpp); a block's cost is the Σ of the
//    self costs of all functions in its parts, so block costs add up exactly to the collected
//    total and harness code (never collected) is charged to no block;
//  - by a map of function-name patterns (programs that are not ours): a block's cost is the
//    inclusive cost of its entry functions minus calls into other blocks' entry functions.
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "harness/model/profile.hpp"
#include "partitioner/callgrind/parser.hpp"

namespace adequa::callgrind {

// The nine events of --cache-sim=yes, in callgrind's order; Table I needs Ir, Dr and Dw.
extern const std::vector<std::string> kCacheEvents;

struct BlockCosts {
  std::string id, group;
  std::uint64_t invocations = 0;  // parts (by parts) or calls into the entry functions (by map)
  CostTable table;                // the functions that ran inside the block
  Costs events;                   // per event, in Attribution::events order
  Costs harness;                  // observer callbacks caught inside the window, not in events
  std::vector<bool> excluded;     // per table function: reached only through those callbacks
};

// Executor observers that run inside the collection window (other observers' on_block_end run
// before the toggle's) are harness overhead, not block cost: the inclusive cost of every call
// into a function matching these patterns is taken out of the block (by parts).
extern const std::vector<std::string> kHarnessPatterns;

struct Attribution {
  std::vector<std::string> events;
  std::vector<BlockCosts> blocks;   // in order of first appearance (or of the map)
  Costs unattributed;               // cost outside every block (other parts, or unmatched code)
  Costs harness;                    // Σ BlockCosts::harness
  Costs total;                      // Σ self of everything read
  std::size_t parts = 0;
  std::vector<std::string> files;
  std::vector<std::string> warnings;
  std::string method;               // "parts" or "function-map"
};

// Reads every part of every file; parts triggered by "block:<id>" go to block id, the others to
// `unattributed`. InputError when no part names a block.
Attribution attribute_by_parts(const std::vector<std::filesystem::path>& files);

// A map for programs that are not ours (`adequa profile import --blocks MAP.json`):
//   {"format": "adequa.callgrind-blocks/1",
//    "blocks": [{"id": "FB1", "group": "Local view", "functions": ["LocalView::*", "lv_*"]}, ...]}
// Patterns are shell globs (`*`, `?`) over the undecorated function name.
struct BlockPattern {
  std::string id, group;
  std::vector<std::string> patterns;
};
std::vector<BlockPattern> load_block_map(const std::filesystem::path& path);
bool glob_match(std::string_view pattern, std::string_view name);
Attribution attribute_by_map(const Loaded& loaded, const std::vector<BlockPattern>& map);

// A Profile (adequa.profile/1): per block every event, per sub-function its self cost, calls,
// shares of the total (extra keys "shares", "miss_rates", "function_calls",
// "function_inclusive"). `groups` gives each block's group (block id -> group) when known;
// `io_blocks` names the harness I/O blocks (BlockSpec::io), kept out of the shares.
Profile to_profile(const Attribution& a, const std::map<std::string, std::string>& groups, json meta,
                   const std::set<std::string>& io_blocks = {});

// Sums several profiles (events, sub-functions, calls; times pooled as mean/std over all n) and
// recomputes shares; meta records each source's meta under "sources".
Profile merge_profiles(const std::vector<Profile>& profiles, const std::vector<std::string>& names);

// Re-derives shares and miss rates of every block from its events (after a merge, or for a
// profile read from a file).
void recompute_shares(Profile& p);

// Table I: one row per algorithm block and one per group, with shares that add to 100 %; the
// harness I/O blocks (Profile io flag) come as separate rows, their shares of everything collected.
struct TableRow {
  std::string name, group;  // group rows: name = group
  bool is_group = false;
  std::uint64_t ir = 0, dr = 0, dw = 0, invocations = 0;
  double cpu_pct = 0, reads_pct = 0, writes_pct = 0;  // shares of Ir, Dr, Dw (%)
  double d1_read_miss = -1, d1_write_miss = -1, ll_miss = -1, i1_miss = -1;  // % (-1: no data)
};
struct Table1 {
  std::vector<TableRow> blocks, groups;
  std::vector<TableRow> io;  // harness I/O blocks, outside the shares
  std::uint64_t total_ir = 0, total_dr = 0, total_dw = 0;  // algorithm blocks only
};
// InputError naming the profile when a block lacks Ir (a profile without callgrind events).
Table1 table1(const Profile& p, const std::string& where);
std::string table1_markdown(const Table1& t, const std::string& title);
std::string table1_csv(const Table1& t);
json table1_json(const Table1& t);

// `--functions`: per function self and inclusive costs, sorted by inclusive cost of the first
// event (then name). JSON: "adequa.callgrind-functions/1".
json functions_json(const Loaded& loaded);
std::string functions_text(const Loaded& loaded, std::size_t limit);

}  // namespace adequa::callgrind
