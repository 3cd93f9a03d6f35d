// The callgrind reader: a line-driven state machine (callgrind-format.md §4) over fixed-size
// chunks of the file. Only the function level is kept (self costs, call edges with their
// inclusive costs); per-line and per-address costs are parsed, checked and summed away, which is
// what keeps memory proportional to the number of distinct functions.
#include "partitioner/callgrind/parser.hpp"

#include <algorithm>
#include <charconv>
#include <cctype>
#include <climits>
#include <cstdio>
#include <cstring>
#include <memory>
#include <regex>

#include "harness/util/error.hpp"
#include "harness/util/signal.hpp"

namespace adequa::callgrind {

// ---------------------------------------------------------------------------------------------
// CostTable

std::size_t CostTable::function_index(const std::string& object, const std::string& name, const std::string& file) {
  std::string key;
  key.reserve(object.size() + name.size() + 1);
  key.append(object).push_back('\x1f');
  key.append(name);
  auto [it, inserted] = index_.try_emplace(std::move(key), functions.size());
  if (inserted) {
    Function f;
    f.name = name;
    f.object = object;
    f.file = file;
    f.self.assign(events.size(), 0);
    functions.push_back(std::move(f));
  } else if (functions[it->second].file.empty() && !file.empty()) {
    functions[it->second].file = file;
  }
  return it->second;
}

void CostTable::add_call(std::size_t caller, std::size_t callee, std::uint64_t count, const std::uint64_t* costs, std::size_t n) {
  if (caller == callee) functions[callee].recursive_calls += count;
  else functions[callee].calls += count;
  const std::uint64_t key = (std::uint64_t(caller) << 32) | std::uint64_t(callee);
  auto [it, inserted] = edge_index_.try_emplace(key, edges.size());
  if (inserted) edges.push_back(CallEdge{caller, callee, 0, Costs(events.size(), 0)});
  CallEdge& e = edges[it->second];
  e.count += count;
  for (std::size_t i = 0; i < n; ++i) e.inclusive[i] += costs[i];
}

Costs CostTable::self_total() const {
  Costs t(events.size(), 0);
  for (const Function& f : functions)
    for (std::size_t i = 0; i < t.size(); ++i) t[i] += f.self[i];
  return t;
}

std::vector<Costs> CostTable::inclusive() const {
  std::vector<Costs> incl;
  incl.reserve(functions.size());
  for (const Function& f : functions) incl.push_back(f.self);
  for (const CallEdge& e : edges) {
    if (e.caller == e.callee) continue;  // merged recursion levels: already in self (§8)
    for (std::size_t i = 0; i < events.size(); ++i) incl[e.caller][i] += e.inclusive[i];
  }
  return incl;
}

int CostTable::event_index(std::string_view name) const {
  for (std::size_t i = 0; i < events.size(); ++i)
    if (events[i] == name) return int(i);
  return -1;
}

void CostTable::merge(const CostTable& other) {
  // Column map other -> this; new events widen every cost vector of this table.
  std::vector<std::size_t> col(other.events.size());
  for (std::size_t i = 0; i < other.events.size(); ++i) {
    int k = event_index(other.events[i]);
    if (k < 0) {
      events.push_back(other.events[i]);
      for (Function& f : functions) f.self.push_back(0);
      for (CallEdge& e : edges) e.inclusive.push_back(0);
      k = int(events.size()) - 1;
    }
    col[i] = std::size_t(k);
  }
  std::vector<std::size_t> fmap(other.functions.size());
  for (std::size_t j = 0; j < other.functions.size(); ++j) {
    const Function& of = other.functions[j];
    std::size_t k = function_index(of.object, of.name, of.file);
    fmap[j] = k;
    Function& f = functions[k];
    for (std::size_t i = 0; i < col.size(); ++i) f.self[col[i]] += of.self[i];
    for (const std::string& d : of.decorated)
      if (f.decorated.size() < 16 && std::find(f.decorated.begin(), f.decorated.end(), d) == f.decorated.end()) f.decorated.push_back(d);
  }
  Costs tmp(events.size());
  for (const CallEdge& e : other.edges) {
    std::fill(tmp.begin(), tmp.end(), 0);
    for (std::size_t i = 0; i < col.size(); ++i) tmp[col[i]] = e.inclusive[i];
    add_call(fmap[e.caller], fmap[e.callee], e.count, tmp.data(), tmp.size());
  }
}

// ---------------------------------------------------------------------------------------------
// Names

std::string undecorate(std::string_view name) {
  int depth = 0;
  for (std::size_t i = 0; i < name.size(); ++i) {
    char c = name[i];
    // `operator<`, `operator()`, `operator->` must not move the bracket depth.
    if (c == 'o' && name.compare(i, 8, "operator") == 0 && (i == 0 || !(std::isalnum((unsigned char)name[i - 1]) || name[i - 1] == '_'))) {
      i += 8;
      if (name.compare(i, 2, "()") == 0) i += 2;
      else
        while (i < name.size() && std::strchr("<>=!+-*/%^&|~,[] ", name[i]) && name[i] != '\0') {
          if (name[i] == ' ' && i + 1 < name.size() && std::isalpha((unsigned char)name[i + 1])) break;
          ++i;
        }
      --i;
      continue;
    }
    if (c == '(' || c == '<' || c == '[') ++depth;
    else if (c == ')' || c == ']' || (c == '>' && !(i > 0 && name[i - 1] == '-'))) depth = std::max(0, depth - 1);
    else if (c == '\'' && depth == 0 && i > 0 && i + 1 < name.size()) return std::string(name.substr(0, i));
  }
  return std::string(name);
}

// ---------------------------------------------------------------------------------------------
// The reader

namespace {

constexpr std::size_t kChunk = 4u << 20;
constexpr std::size_t kNone = std::size_t(-1);

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string show(std::string_view line) {
  std::string s(line.substr(0, 80));
  if (line.size() > 80) s += "...";
  return "'" + s + "'";
}

struct NamePool {
  std::unordered_map<std::uint64_t, std::string> names;
};

class Reader {
 public:
  Reader(std::string where, const PartSink& sink, const ParseOptions& opt) : where_(std::move(where)), sink_(sink), opt_(opt) {}

  void line(std::string_view s) {
    ++lineno_;
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    if (s.empty() || s[0] == '#') return;
    ++meaningful_;
    if (expect_ != Expect::Nothing) return follow_up(s);
    char c = s[0];
    if ((c >= '0' && c <= '9') || c == '+' || c == '-' || c == '*') return cost_line(s);
    std::size_t k = 0;
    while (k < s.size() && (std::isalnum((unsigned char)s[k]) || s[k] == '_')) ++k;
    if (k > 0 && k < s.size() && s[k] == '=') return spec_line(s.substr(0, k), s.substr(k + 1));
    if (k > 0 && k < s.size() && s[k] == ':') return header_line(s.substr(0, k), trim(s.substr(k + 1)));
    unknown(s);
  }

  void finish() {
    if (expect_ != Expect::Nothing)
      fail(lineno_, "the end of the file", expect_ == Expect::Call ? "the call cost line after calls=" : "the position line after a jump line");
    if (meaningful_ == 0) fail(lineno_, lineno_ == 0 ? "an empty file" : "only comments and blank lines", "a callgrind profile (an 'events:' header and cost lines)");
    if (open_) close_part(true);
    if (emitted_ == 0) fail(lineno_, "no 'events:' line (the file ends after its first header lines)", "an 'events:' line and the body of at least one part");
  }

 private:
  enum class Expect { Nothing, Call, Jump };

  static std::string_view trim(std::string_view v) {
    while (!v.empty() && is_space(v.front())) v.remove_prefix(1);
    while (!v.empty() && is_space(v.back())) v.remove_suffix(1);
    return v;
  }

  [[noreturn]] void fail(std::size_t line, const std::string& found, const std::string& expected) const {
    throw InputError(where_ + ":" + std::to_string(line), found, expected);
  }

  [[noreturn]] void unknown(std::string_view s) const {
    if (!seen_callgrind_)
      fail(lineno_, show(s) + " (not a callgrind file)", "a callgrind header line such as 'version: 1', 'creator:' or 'events:'");
    fail(lineno_, "an unknown line type " + show(s), "a header line (key: value), a specification (fn=, calls=, ...) or a cost line");
  }

  void begin_part_if_needed() {
    if (open_ && !after_totals_) return;
    if (open_) close_part(false);
    open_ = true;
    after_totals_ = false;
    body_ = false;
    part_ = Part{};
    part_total_.clear();
    part_.info.file = where_;
    part_.info.first_line = lineno_;
    part_.info.creator = creator_;
    part_.info.cmd = cmd_;
    part_.info.version = version_;
    part_.info.pid = pid_;
    part_.info.thread = thread_;
    part_.info.positions = {"line"};
    npos_ = 1;
    have_events_ = false;
    ob_.clear();
    fl_.clear();
    pos_file_.clear();
    fn_ = kNone;
    clear_pending();
  }

  void close_part(bool at_eof) {
    PartInfo& in = part_.info;
    if (!in.has_totals && (body_ || have_events_) && creator_.rfind("callgrind", 0) == 0)
      fail(lineno_, at_eof ? "the end of the file inside part " + std::to_string(in.part) + " (which began at line " + std::to_string(in.first_line) + ")"
                           : "a new part before the 'totals:' line of part " + std::to_string(in.part),
           "a 'totals:' line closing each part written by callgrind (the file looks truncated)");
    if (!have_events_ && !body_ && !in.has_totals) {  // only file-level headers: nothing to report
      open_ = false;
      return;
    }
    if (in.has_totals && opt_.check_totals) {
      Costs sum = part_.table.self_total();
      for (std::size_t i = 0; i < sum.size(); ++i) {
        std::uint64_t t = i < in.totals.size() ? in.totals[i] : 0;
        if (t != sum[i])
          fail(totals_line_, "totals " + part_.table.events[i] + " = " + std::to_string(t),
               "the sum of the self costs of part " + std::to_string(in.part) + ", " + std::to_string(sum[i]));
      }
    }
    open_ = false;
    ++emitted_;
    sink_(std::move(part_));
  }

  void clear_pending() {
    cob_set_ = cfi_set_ = cfn_set_ = false;
    cob_.clear();
    cfi_.clear();
    cfn_.clear();
  }

  // ---- numbers -------------------------------------------------------------------------------

  // Parses one unsigned number (decimal or 0x hex) at s[i]; advances i. False when none.
  static bool number(std::string_view s, std::size_t& i, std::uint64_t& out) {
    std::size_t j = i;
    std::uint64_t v = 0;
    if (j + 1 < s.size() && s[j] == '0' && (s[j + 1] == 'x' || s[j + 1] == 'X')) {
      j += 2;
      std::size_t start = j;
      for (; j < s.size(); ++j) {
        char c = s[j];
        unsigned d;
        if (c >= '0' && c <= '9') d = unsigned(c - '0');
        else if (c >= 'a' && c <= 'f') d = unsigned(c - 'a' + 10);
        else if (c >= 'A' && c <= 'F') d = unsigned(c - 'A' + 10);
        else break;
        if (v >> 60) return false;
        v = v * 16 + d;
      }
      if (j == start) return false;
    } else {
      std::size_t start = j;
      for (; j < s.size() && s[j] >= '0' && s[j] <= '9'; ++j) {
        std::uint64_t d = std::uint64_t(s[j] - '0');
        if (v > (UINT64_MAX - d) / 10) return false;
        v = v * 10 + d;
      }
      if (j == start) return false;
    }
    if (j < s.size() && !is_space(s[j])) return false;
    out = v;
    i = j;
    return true;
  }

  static void skip_space(std::string_view s, std::size_t& i) {
    while (i < s.size() && is_space(s[i])) ++i;
  }

  // One subposition token: `*`, `+N`, `-N`, N or 0xN (§6). Only validated: function-level costs
  // do not depend on positions.
  bool position(std::string_view s, std::size_t& i) const {
    if (i >= s.size()) return false;
    if (s[i] == '*') {
      ++i;
      return i == s.size() || is_space(s[i]);
    }
    if (s[i] == '+' || s[i] == '-') ++i;
    std::uint64_t v;
    return number(s, i, v);
  }

  // Positions then up to |events| costs into costs_ (zero-filled); returns the count read.
  std::size_t costs(std::string_view s, const char* what) {
    std::size_t i = 0;
    for (std::size_t p = 0; p < npos_; ++p) {
      skip_space(s, i);
      if (!position(s, i))
        fail(lineno_, show(s), std::string(what) + " starting with " + std::to_string(npos_) + " subposition(s) (" + join_positions() + ": number, +N, -N or *)");
    }
    std::size_t n = 0;
    const std::size_t ne = part_.table.events.size();
    for (;;) {
      skip_space(s, i);
      if (i >= s.size()) break;
      if (n == ne)
        fail(lineno_, "more than " + std::to_string(ne) + " cost column(s) in " + show(s),
             "at most one cost per event of the 'events:' line (" + std::to_string(ne) + ")");
      std::uint64_t v;
      if (!number(s, i, v)) fail(lineno_, show(s), std::string(what) + " with unsigned 64-bit costs");
      costs_[n++] = v;
    }
    return n;
  }

  std::string join_positions() const {
    std::string r;
    for (const auto& p : part_.info.positions) r += (r.empty() ? "" : " ") + p;
    return r;
  }

  void need_body(std::string_view s) {
    if (!open_ || after_totals_ || !have_events_) {
      if (!seen_callgrind_) unknown(s);
      fail(lineno_, show(s), "an 'events:' header line before the first cost or specification line of a part");
    }
    body_ = true;
  }

  // ---- lines ---------------------------------------------------------------------------------

  void cost_line(std::string_view s) {
    need_body(s);
    if (fn_ == kNone) fail(lineno_, "a cost line " + show(s) + " before any fn=", "an 'fn=' line naming the function that owns the costs");
    std::fill(costs_.begin(), costs_.end(), 0);
    std::size_t n = costs(s, "a cost line");
    std::uint64_t* self = part_.table.functions[fn_].self.data();
    // Self costs and the part's total must not wrap at 2^64 (a wrapped total "matched" totals:).
    if (part_total_.size() != costs_.size()) part_total_.assign(costs_.size(), 0);
    for (std::size_t i = 0; i < n; ++i)
      if (__builtin_add_overflow(self[i], costs_[i], &self[i]) || __builtin_add_overflow(part_total_[i], costs_[i], &part_total_[i]))
        fail(lineno_, "costs of event " + part_.table.events[i] + " summing beyond 2^64 - 1", "costs that fit an unsigned 64-bit count");
  }

  void follow_up(std::string_view s) {
    Expect e = expect_;
    expect_ = Expect::Nothing;
    char c = s[0];
    if (!((c >= '0' && c <= '9') || c == '+' || c == '-' || c == '*'))
      fail(lineno_, show(s), e == Expect::Call ? "the call cost line (positions and inclusive costs) after calls= of line " + std::to_string(lineno_ - 1)
                                               : "the position line after a jump line");
    std::fill(costs_.begin(), costs_.end(), 0);
    std::size_t n = costs(s, e == Expect::Call ? "a call cost line" : "a jump position line");
    if (e == Expect::Jump) return;
    part_.table.add_call(fn_, callee_, call_count_, costs_.data(), n);
  }

  // Resolves `(id) name`, `(id)` or `name` in one of the three pools (§5).
  std::string resolve(NamePool& pool, std::string_view v, const char* spec) {
    if (v.size() >= 2 && v[0] == '(' && v[1] >= '0' && v[1] <= '9') {
      std::size_t close = v.find(')');
      std::size_t i = 1;
      std::uint64_t id = 0;
      if (close == std::string_view::npos) fail(lineno_, show(v), std::string("a compressed name '(ID)' or '(ID) name' after ") + spec + "=");
      for (; i < close; ++i) {
        if (v[i] < '0' || v[i] > '9') fail(lineno_, show(v), std::string("a numeric name ID after ") + spec + "=(");
        id = id * 10 + std::uint64_t(v[i] - '0');
      }
      std::string_view rest = trim(v.substr(close + 1));
      if (!rest.empty()) {
        auto [it, inserted] = pool.names.try_emplace(id, rest);
        if (!inserted && it->second != rest) {
          if (part_.info.warnings.size() < 20)
            part_.info.warnings.push_back(where_ + ":" + std::to_string(lineno_) + ": name ID " + std::to_string(id) + " re-defined from '" + it->second + "' to '" + std::string(rest) + "'");
          it->second = std::string(rest);
        }
        return it->second;
      }
      auto it = pool.names.find(id);
      if (it == pool.names.end())
        fail(lineno_, std::string(spec) + "=(" + std::to_string(id) + ") used before its definition", "a name defined earlier as '" + std::string(spec) + "=(" + std::to_string(id) + ") NAME'");
      return it->second;
    }
    return std::string(v);
  }

  std::size_t function(const std::string& object, const std::string& raw, const std::string& file) {
    std::string name = undecorate(raw);
    std::size_t k = part_.table.function_index(object, name, file);
    if (name.size() != raw.size()) {
      auto& d = part_.table.functions[k].decorated;
      if (d.size() < 16 && std::find(d.begin(), d.end(), raw) == d.end()) d.push_back(raw);
    }
    return k;
  }

  void spec_line(std::string_view key, std::string_view v) {
    need_body(key);
    auto is = [&](const char* k) { return key == k; };
    if (is("fn")) {
      std::string raw = resolve(functions_, v, "fn");
      if (raw.empty()) fail(lineno_, "an empty function name", "fn=NAME");
      fn_ = function(ob_, raw, fl_);
      clear_pending();
    } else if (is("fl")) {
      fl_ = resolve(files_, v, "fl");
      pos_file_ = fl_;
    } else if (is("fi") || is("fe")) {
      pos_file_ = resolve(files_, v, "fi");
    } else if (is("ob")) {
      ob_ = resolve(objects_, v, "ob");
    } else if (is("cob")) {
      cob_ = resolve(objects_, v, "cob");
      cob_set_ = true;
    } else if (is("cfi") || is("cfl")) {
      cfi_ = resolve(files_, v, "cfi");
      cfi_set_ = true;
    } else if (is("cfn")) {
      cfn_ = resolve(functions_, v, "cfn");
      cfn_set_ = true;
    } else if (is("calls")) {
      if (fn_ == kNone) fail(lineno_, "calls= before any fn=", "an 'fn=' line naming the calling function");
      if (!cfn_set_) fail(lineno_, "calls= without a preceding cfn=", "a 'cfn=' line naming the called function");
      std::size_t i = 0;
      skip_space(v, i);
      std::uint64_t count;
      if (!number(v, i, count)) fail(lineno_, show(v), "calls=<count> <target position>");
      for (std::size_t p = 0; p < npos_; ++p) {
        skip_space(v, i);
        if (i >= v.size()) break;  // some writers omit the target
        if (!position(v, i)) fail(lineno_, show(v), "calls=<count> <target position(s): number, +N, -N or *>");
      }
      call_count_ = count;
      callee_ = function(cob_set_ ? cob_ : ob_, cfn_, cfi_set_ ? cfi_ : pos_file_);
      clear_pending();
      expect_ = Expect::Call;
    } else if (is("jump") || is("jcnd")) {
      expect_ = Expect::Jump;  // jump arcs do not carry self cost (§4)
    } else if (is("jfi")) {
      resolve(files_, v, "jfi");
    } else if (is("jfn")) {
      resolve(functions_, v, "jfn");
    } else if (is("ln")) {
      // writer debug output: ignored
    } else {
      fail(lineno_, "an unknown line type '" + std::string(key) + "='", "one of fn=, fl=, fi=, fe=, ob=, cob=, cfi=, cfl=, cfn=, calls=, jump=, jcnd=, jfi=, jfn=");
    }
  }

  Costs numbers(std::string_view v, const char* key) {
    Costs out;
    std::size_t i = 0;
    for (;;) {
      skip_space(v, i);
      if (i >= v.size()) break;
      std::uint64_t x;
      if (!number(v, i, x)) fail(lineno_, show(v), std::string("'") + key + ":' followed by unsigned numbers");
      out.push_back(x);
    }
    return out;
  }

  void header_line(std::string_view key, std::string_view v) {
    auto is = [&](const char* k) { return key == k; };
    static const char* known[] = {"version", "creator", "pid", "thread", "part", "cmd", "desc", "positions", "events", "event", "summary", "totals"};
    bool ok = false;
    for (const char* k : known) ok = ok || key == k;
    if (!ok) unknown(key);
    seen_callgrind_ = true;
    if (is("totals")) {
      if (!open_ || after_totals_ || !have_events_) fail(lineno_, "'totals:' outside a part", "'events:' and the part's body before 'totals:'");
      part_.info.totals = numbers(v, "totals");
      if (part_.info.totals.size() > part_.table.events.size())
        fail(lineno_, std::to_string(part_.info.totals.size()) + " totals", "at most one per event (" + std::to_string(part_.table.events.size()) + ")");
      part_.info.has_totals = true;
      totals_line_ = lineno_;
      after_totals_ = true;
      return;
    }
    if (is("summary") && open_ && !after_totals_) {  // header, or an old file's trailing summary
      part_.info.summary = numbers(v, "summary");
      part_.info.has_summary = true;
      for (std::uint64_t x : part_.info.summary) part_.info.summary_wrapped = part_.info.summary_wrapped || x >= (std::uint64_t(1) << 63);
      return;
    }
    // Any other header after a body begins a new part (combined dumps, §3).
    if (open_ && body_ && !after_totals_) close_part(false);
    begin_part_if_needed();
    PartInfo& in = part_.info;
    if (is("version")) {
      version_ = in.version = std::string(v);
      std::size_t i = 0;
      std::uint64_t major = 0;
      if (!number(v.substr(0, v.find('.')), i, major)) fail(lineno_, show(v), "a format version number");
      if (major >= 2) fail(lineno_, "format version " + std::string(v), "callgrind format version 1");
    } else if (is("creator")) {
      creator_ = in.creator = std::string(v);
    } else if (is("cmd")) {
      cmd_ = in.cmd = std::string(v);
    } else if (is("pid")) {
      std::size_t i = 0;
      std::uint64_t x = 0;
      if (!number(v, i, x)) fail(lineno_, show(v), "pid: <number>");
      pid_ = in.pid = x;
    } else if (is("thread") || is("part")) {
      std::size_t i = 0;
      std::uint64_t x = 0;
      if (!number(v, i, x) || x > INT_MAX) fail(lineno_, show(v), std::string(key) + ": <number>");
      (is("thread") ? in.thread : in.part) = int(x);
      if (is("thread")) thread_ = int(x);
    } else if (is("desc")) {
      if (v.rfind("Trigger:", 0) == 0) in.trigger = std::string(trim(v.substr(8)));
    } else if (is("positions")) {
      if (body_) fail(lineno_, "'positions:' inside a part's body", "'positions:' in the header");
      in.positions.clear();
      std::size_t i = 0;
      while (i < v.size()) {
        skip_space(v, i);
        std::size_t j = i;
        while (j < v.size() && !is_space(v[j])) ++j;
        if (j > i) {
          std::string p(v.substr(i, j - i));
          if (p != "instr" && p != "line" && p != "bb") fail(lineno_, "position kind '" + p + "'", "instr, bb or line");
          in.positions.push_back(p);
        }
        i = j;
      }
      if (in.positions.empty()) fail(lineno_, "an empty 'positions:' line", "one or more of instr, bb, line");
      npos_ = in.positions.size();
    } else if (is("events")) {
      if (have_events_) fail(lineno_, "a second 'events:' line in part " + std::to_string(in.part), "one 'events:' line per part");
      std::vector<std::string> ev;
      std::size_t i = 0;
      while (i < v.size()) {
        skip_space(v, i);
        std::size_t j = i;
        while (j < v.size() && !is_space(v[j])) ++j;
        if (j > i) ev.emplace_back(v.substr(i, j - i));
        i = j;
      }
      if (ev.empty()) fail(lineno_, "an empty 'events:' line", "the names of the cost columns");
      for (std::size_t a = 0; a < ev.size(); ++a)
        for (std::size_t b = 0; b < a; ++b)
          if (ev[a] == ev[b]) fail(lineno_, "event " + ev[a] + " named twice on the 'events:' line", "each cost column named once");
      part_.table.events = ev;
      costs_.assign(ev.size(), 0);
      have_events_ = true;
    } else if (is("summary")) {
      in.summary = numbers(v, "summary");
      in.has_summary = true;
    }
    // event: long names and derived events are optional (§3)
  }

  std::string where_;
  const PartSink& sink_;
  ParseOptions opt_;
  std::size_t lineno_ = 0, meaningful_ = 0, totals_line_ = 0, emitted_ = 0;
  Costs part_total_;  // sum of the self costs of the open part, checked for overflow
  bool seen_callgrind_ = false, open_ = false, after_totals_ = false, body_ = false, have_events_ = false;
  std::string creator_, cmd_, version_;
  std::uint64_t pid_ = 0;
  int thread_ = 0;
  Part part_;
  std::size_t npos_ = 1;
  NamePool objects_, files_, functions_;
  std::string ob_, fl_, pos_file_;
  std::size_t fn_ = kNone, callee_ = kNone;
  std::string cob_, cfi_, cfn_;
  bool cob_set_ = false, cfi_set_ = false, cfn_set_ = false;
  std::uint64_t call_count_ = 0;
  Expect expect_ = Expect::Nothing;
  Costs costs_;
};

// Splits a buffer into lines; returns the offset of the incomplete last line.
std::size_t feed_lines(Reader& r, std::string_view buf) {
  std::size_t start = 0;
  for (;;) {
    const void* nl = std::memchr(buf.data() + start, '\n', buf.size() - start);
    if (!nl) return start;
    std::size_t end = std::size_t(static_cast<const char*>(nl) - buf.data());
    r.line(buf.substr(start, end - start));
    start = end + 1;
  }
}

}  // namespace

void parse_text(std::string_view text, const std::string& where, const PartSink& sink, const ParseOptions& opt) {
  Reader r(where, sink, opt);
  std::size_t rest = feed_lines(r, text);
  if (rest < text.size()) r.line(text.substr(rest));
  r.finish();
}

void parse_file(const std::filesystem::path& path, const PartSink& sink, const ParseOptions& opt) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw InputError(path.string(), "not a regular file (a FIFO, device or folder)", "a callgrind file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path.string(), "a file that cannot be opened (" + std::string(std::strerror(errno)) + ")", "a readable callgrind file");
  Reader r(path.string(), sink, opt);
  std::string buf;
  std::size_t keep = 0;  // bytes of an incomplete line carried over from the previous chunk
  for (;;) {
    check_interrupt();
    buf.resize(keep + kChunk);
    std::size_t n = std::fread(buf.data() + keep, 1, kChunk, f.get());
    if (n == 0) break;
    std::string_view data(buf.data(), keep + n);
    std::size_t rest = feed_lines(r, data);
    keep = data.size() - rest;
    std::memmove(buf.data(), buf.data() + rest, keep);
  }
  if (std::ferror(f.get())) throw InputError(path.string(), "a read error", "a readable callgrind file");
  if (keep) r.line(std::string_view(buf.data(), keep));
  r.finish();
}

std::vector<std::filesystem::path> profile_files(const std::filesystem::path& base) {
  namespace fs = std::filesystem;
  fs::path dir = base.has_parent_path() ? base.parent_path() : fs::path(".");
  const std::string stem = base.filename().string();
  struct Entry {
    long part, thread;
    fs::path path;
  };
  std::vector<Entry> found;
  std::error_code ec;
  if (fs::is_directory(dir, ec)) {
    const std::regex re("^" + std::regex_replace(stem, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") + R"((?:\.(\d+))?(?:-(\d+))?$)");
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      std::smatch m;
      std::string name = e.path().filename().string();
      if (!e.is_regular_file() || !std::regex_match(name, m, re)) continue;
      if (e.file_size() == 0) continue;  // the empty base file of --separate-threads=yes (§11)
      // A part or thread number beyond a long (cg.out.99999999999999999999) threw std::out_of_range.
      long part = LONG_MAX, thread = 0;
      for (int g : {1, 2}) {
        if (!m[g].matched) continue;
        const std::string digits = m[g].str();
        long v = 0;
        auto [end, err] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
        if (err != std::errc() || end != digits.data() + digits.size())
          throw InputError(e.path().string(), std::string("a ") + (g == 1 ? "part" : "thread") + " number " + digits + " beside " + base.string(),
                           "the part and thread numbers callgrind gives its files (below 2^63)");
        (g == 1 ? part : thread) = v;
      }
      found.push_back({part, thread, e.path()});
    }
  }
  std::sort(found.begin(), found.end(), [](const Entry& a, const Entry& b) { return std::tie(a.part, a.thread) < std::tie(b.part, b.thread); });
  std::vector<fs::path> out;
  for (auto& e : found) out.push_back(e.path);
  if (out.empty()) out.push_back(base);  // let the parser say what is wrong with it
  return out;
}

Loaded load_files(const std::vector<std::filesystem::path>& files, const ParseOptions& opt) {
  Loaded L;
  for (const auto& f : files) {
    L.files.push_back(f.string());
    parse_file(f, [&](Part&& p) {
      L.table.merge(p.table);
      L.parts.push_back(std::move(p.info));
    }, opt);
  }
  return L;
}

}  // namespace adequa::callgrind
