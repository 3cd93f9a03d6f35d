#pragma once
// partitioner/callgrind: reads callgrind output (any callgrind file, format version 1), attributes
// its costs to functional blocks and prints the paper's Table I. This header is the parser: a
// streaming reader that hands over one cost table per part, so memory grows with the number of
// distinct functions, never with the file size (callgrind-format.md §1–§8).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace adequa::callgrind {

using Costs = std::vector<std::uint64_t>;  // one count per event, in the table's event order

// One function, identified by (object, undecorated name) (§8): recursion levels `f'2` and caller
// contexts `f'g` are merged into `f`; code under fi=/fe= stays with its function.
struct Function {
  std::string name;    // undecorated
  std::string object;  // ELF object (ob=), "" when the file names none
  std::string file;    // source file of its first fn= (fl=)
  Costs self;          // exclusive cost (§7)
  std::uint64_t calls = 0;            // calls into it from other functions
  std::uint64_t recursive_calls = 0;  // calls from itself (merged recursion levels)
  std::vector<std::string> decorated; // raw names seen with a decoration, e.g. "fib(int)'2"
};

struct CallEdge {
  std::size_t caller, callee;  // indices into CostTable::functions
  std::uint64_t count = 0;
  Costs inclusive;             // inclusive cost of the callee during these calls
};

// Functions and call edges of one part, or of several parts merged.
class CostTable {
 public:
  std::vector<std::string> events;
  std::vector<Function> functions;
  std::vector<CallEdge> edges;

  // Index of (object, name) (already undecorated), created with zero cost when new.
  std::size_t function_index(const std::string& object, const std::string& name, const std::string& file);
  // Adds count and inclusive costs to the edge caller -> callee (self-edges count as recursion).
  void add_call(std::size_t caller, std::size_t callee, std::uint64_t count, const std::uint64_t* costs, std::size_t n);
  // Σ self over all functions, per event.
  Costs self_total() const;
  // incl(F) = self(F) + Σ edges F -> G, G ≠ F (§7, recursion merged). Cycles across different
  // functions (A -> B -> A) inflate this, as they do in callgrind_annotate.
  std::vector<Costs> inclusive() const;
  // Adds other's functions and edges, matching events by name; events new to this table are
  // appended (older functions get 0 for them).
  void merge(const CostTable& other);
  int event_index(std::string_view name) const;  // -1 when absent
  bool empty() const { return functions.empty(); }

 private:
  std::unordered_map<std::string, std::size_t> index_;
  std::unordered_map<std::uint64_t, std::size_t> edge_index_;
};

// What a part's header says (§3).
struct PartInfo {
  std::string file;          // path it was read from
  std::size_t first_line = 0;
  int part = 0;              // part: (0 when absent)
  int thread = 0;            // thread: (0 when absent)
  std::uint64_t pid = 0;
  std::string creator, cmd, version;
  std::string trigger;       // desc: Trigger: ..., e.g. "Client Request: block:FB1"
  std::vector<std::string> positions;  // e.g. {"instr", "line"}
  Costs summary;             // summary: as written (unreliable, §11)
  bool has_summary = false, summary_wrapped = false;  // wrapped: some value >= 2^63
  Costs totals;              // totals: as written
  bool has_totals = false;
  std::vector<std::string> warnings;  // e.g. an ID re-defined with a different name
};

struct Part {
  PartInfo info;
  CostTable table;
};

// Receives each part as soon as its totals: line (or the end of the file) is read.
using PartSink = std::function<void(Part&&)>;

struct ParseOptions {
  // Check Σ self == totals: for every event of every part (§10 step 6); InputError otherwise.
  bool check_totals = true;
};

// Parses a callgrind file, reading it in fixed-size chunks. InputError("FILE:LINE", found,
// expected) on bad input: an empty file, a non-callgrind file, an unknown line type, a cost line
// before any fn=, more cost columns than events, a truncated file (a part without totals: in a
// file written by callgrind), a bad number or name ID.
void parse_file(const std::filesystem::path& path, const PartSink& sink, const ParseOptions& opt = {});
// The same on text already in memory; `where` names it in messages.
void parse_text(std::string_view text, const std::string& where, const PartSink& sink, const ParseOptions& opt = {});

// Undecorated function name: drops the suffix from the first top-level `'` (outside (), <>, [])
// that is followed by a digit run or a name (§8): "fib(int)'2" -> "fib(int)", "B'A" -> "B".
std::string undecorate(std::string_view name);

// The files of one profile run: base, base.N (dumps), base-NN and base.N-NN (threads), sorted,
// empty files skipped (§1). A base that is not empty is returned alone unless siblings exist.
std::vector<std::filesystem::path> profile_files(const std::filesystem::path& base);

// Everything in a set of files, all parts merged, plus the header of each part.
struct Loaded {
  CostTable table;
  std::vector<PartInfo> parts;
  std::vector<std::string> files;
};
Loaded load_files(const std::vector<std::filesystem::path>& files, const ParseOptions& opt = {});

}  // namespace adequa::callgrind
