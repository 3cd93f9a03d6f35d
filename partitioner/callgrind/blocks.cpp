// Block attribution, profiles and Table I (callgrind-format.md §10; paper-tables.md Table I).
#include "partitioner/callgrind/blocks.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <set>

#include "harness/util/error.hpp"

namespace adequa::callgrind {

const std::vector<std::string> kCacheEvents = {"Ir", "Dr", "Dw", "I1mr", "D1mr", "D1mw", "ILmr", "DLmr", "DLmw"};
const std::vector<std::string> kHarnessPatterns = {"*::on_block_begin(adequa::BlockEvent const&)", "*::on_block_end(adequa::BlockEvent const&)"};

namespace {

constexpr const char* kBlockTrigger = "Client Request: block:";

// Costs of `table` re-ordered to `events` (0 for events the table lacks).
Costs reorder(const Costs& c, const std::vector<std::string>& from, const std::vector<std::string>& to) {
  Costs out(to.size(), 0);
  for (std::size_t i = 0; i < from.size() && i < c.size(); ++i) {
    auto it = std::find(to.begin(), to.end(), from[i]);
    if (it != to.end()) out[std::size_t(it - to.begin())] += c[i];
  }
  return out;
}

void add_events(std::vector<std::string>& all, const std::vector<std::string>& more) {
  for (const auto& e : more)
    if (std::find(all.begin(), all.end(), e) == all.end()) all.push_back(e);
}

std::map<std::string, std::uint64_t> event_map(const std::vector<std::string>& events, const Costs& c) {
  std::map<std::string, std::uint64_t> m;
  for (std::size_t i = 0; i < events.size(); ++i) m[events[i]] = i < c.size() ? c[i] : 0;
  return m;
}

std::string base_name(const std::string& path) {
  auto k = path.find_last_of('/');
  return k == std::string::npos ? path : path.substr(k + 1);
}

// Display keys of a table's functions: the name, or "name [object]" when two objects share it.
std::vector<std::string> function_keys(const CostTable& t) {
  std::map<std::string, int> seen;
  for (const auto& f : t.functions) seen[f.name]++;
  std::vector<std::string> keys;
  for (const auto& f : t.functions) keys.push_back(seen[f.name] > 1 ? f.name + " [" + base_name(f.object) + "]" : f.name);
  return keys;
}

double pct(std::uint64_t part, std::uint64_t whole) { return whole ? 100.0 * double(part) / double(whole) : 0.0; }
double rate(std::uint64_t miss, std::uint64_t access) { return access ? 100.0 * double(miss) / double(access) : -1.0; }

// Rounds percentages to 2 decimals so that the printed values add to exactly 100.00 (largest
// remainder); a column whose total is 0 is left as is.
std::vector<double> round_to_100(const std::vector<double>& v) {
  double s = std::accumulate(v.begin(), v.end(), 0.0);
  if (v.empty() || s <= 0) return v;
  std::vector<long long> cents(v.size());
  std::vector<std::pair<double, std::size_t>> rem;
  long long sum = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    double c = v[i] * 100.0;
    cents[i] = (long long)std::floor(c);
    sum += cents[i];
    rem.push_back({c - double(cents[i]), i});
  }
  std::sort(rem.begin(), rem.end(), [](auto& a, auto& b) { return a.first > b.first; });
  for (std::size_t k = 0; sum < 10000 && k < rem.size(); ++k, ++sum) cents[rem[k].second]++;
  std::vector<double> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) out[i] = double(cents[i]) / 100.0;
  return out;
}

std::uint64_t ev(const std::map<std::string, std::uint64_t>& m, const char* k) {
  auto it = m.find(k);
  return it == m.end() ? 0 : it->second;
}

bool has(const std::map<std::string, std::uint64_t>& m, const char* k) { return m.count(k) != 0; }

}  // namespace

// ---------------------------------------------------------------------------------------------

// Takes the observer callbacks out of a block (kHarnessPatterns): its events lose the inclusive
// cost of every call into them from outside them, and the functions reached only through them
// (a recorder's formatting code) are marked excluded. Helpers they share with the block (malloc,
// memcpy) stay whole in the per-function detail.
static void remove_harness(BlockCosts& b) {
  const CostTable& t = b.table;
  const std::size_t nf = t.functions.size(), ne = t.events.size();
  std::vector<bool> x(nf, false);
  for (std::size_t f = 0; f < nf; ++f)
    for (const auto& pat : kHarnessPatterns) x[f] = x[f] || glob_match(pat, t.functions[f].name);
  Costs harness(ne, 0);
  for (const CallEdge& e : t.edges)
    if (x[e.callee] && !x[e.caller])
      for (std::size_t i = 0; i < ne; ++i) harness[i] += e.inclusive[i];
  // Functions whose every caller is excluded are harness code too (fixpoint).
  std::vector<std::vector<std::size_t>> callers(nf);
  for (const CallEdge& e : t.edges)
    if (e.caller != e.callee) callers[e.callee].push_back(e.caller);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t f = 0; f < nf; ++f) {
      if (x[f] || callers[f].empty()) continue;
      bool all = std::all_of(callers[f].begin(), callers[f].end(), [&](std::size_t c) { return bool(x[c]); });
      if (all) x[f] = changed = true;
    }
  }
  Costs self = t.self_total();
  for (std::size_t i = 0; i < ne; ++i) self[i] -= std::min(self[i], harness[i]);
  b.events = self;  // in the table's event order; re-ordered by the caller
  b.harness = harness;
  b.excluded = x;
}

Attribution attribute_by_parts(const std::vector<std::filesystem::path>& files) {
  Attribution a;
  a.method = "parts";
  std::map<std::string, std::size_t> index;
  std::vector<std::string> other_events;
  Costs other;
  for (const auto& path : files) {
    a.files.push_back(path.string());
    parse_file(path, [&](Part&& p) {
      ++a.parts;
      for (auto& w : p.info.warnings) a.warnings.push_back(w);
      if (p.info.trigger.rfind(kBlockTrigger, 0) == 0) {
        std::string id = p.info.trigger.substr(std::strlen(kBlockTrigger));
        auto [it, inserted] = index.try_emplace(id, a.blocks.size());
        if (inserted) a.blocks.push_back(BlockCosts{id, "", 0, {}, {}, {}, {}});
        BlockCosts& b = a.blocks[it->second];
        b.invocations++;
        b.table.merge(p.table);
      } else {
        // Program termination, callgrind_control -d, ... : collected outside every block.
        Costs s = p.table.self_total();
        add_events(other_events, p.table.events);
        Costs r = reorder(s, p.table.events, other_events);
        other.resize(other_events.size(), 0);
        for (std::size_t i = 0; i < r.size(); ++i) other[i] += r[i];
      }
    });
  }
  if (a.blocks.empty())
    throw InputError(files.empty() ? std::string("callgrind") : files.front().string(),
                     std::to_string(a.parts) + " part(s), none triggered by a block dump",
                     "parts whose 'desc: Trigger:' reads 'Client Request: block:<id>' (a run of `adequa run --callgrind` under callgrind); "
                     "use --blocks MAP.json for other programs");
  for (const auto& b : a.blocks) add_events(a.events, b.table.events);
  add_events(a.events, other_events);
  a.total.assign(a.events.size(), 0);
  a.harness.assign(a.events.size(), 0);
  for (auto& b : a.blocks) {
    remove_harness(b);
    b.events = reorder(b.events, b.table.events, a.events);
    b.harness = reorder(b.harness, b.table.events, a.events);
    for (std::size_t i = 0; i < a.events.size(); ++i) {
      a.total[i] += b.events[i] + b.harness[i];
      a.harness[i] += b.harness[i];
    }
  }
  a.unattributed = reorder(other, other_events, a.events);
  for (std::size_t i = 0; i < a.events.size(); ++i) a.total[i] += a.unattributed[i];
  return a;
}

bool glob_match(std::string_view p, std::string_view s) {
  // Iterative matcher with one backtrack point for the last `*`.
  std::size_t i = 0, j = 0, star = std::string_view::npos, mark = 0;
  while (j < s.size()) {
    if (i < p.size() && (p[i] == '?' || p[i] == s[j])) {
      ++i;
      ++j;
    } else if (i < p.size() && p[i] == '*') {
      star = i++;
      mark = j;
    } else if (star != std::string_view::npos) {
      i = star + 1;
      j = ++mark;
    } else {
      return false;
    }
  }
  while (i < p.size() && p[i] == '*') ++i;
  return i == p.size();
}

std::vector<BlockPattern> load_block_map(const std::filesystem::path& path) {
  json j = load_json_file(path);
  JsonView root(j, path.string());
  root.require_format("adequa.callgrind-blocks/1");
  JsonView bl = root.at("blocks");
  bl.require_array();
  std::vector<BlockPattern> out;
  std::set<std::string> ids;
  for (std::size_t i = 0; i < bl.size(); ++i) {
    JsonView b = bl.at(i);
    b.require_object();
    b.allow_only({"id", "group", "functions"});
    BlockPattern bp;
    bp.id = b.at("id").get_string();
    if (bp.id.empty() || !ids.insert(bp.id).second) b.at("id").fail("a unique, non-empty block id");
    bp.group = b.string_or("group", bp.id);
    JsonView fs = b.at("functions");
    fs.require_array();
    for (std::size_t k = 0; k < fs.size(); ++k) bp.patterns.push_back(fs.at(k).get_string());
    if (bp.patterns.empty()) fs.fail("at least one function name pattern");
    out.push_back(std::move(bp));
  }
  if (out.empty()) bl.fail("at least one block");
  return out;
}

Attribution attribute_by_map(const Loaded& loaded, const std::vector<BlockPattern>& map) {
  Attribution a;
  a.method = "function-map";
  a.parts = loaded.parts.size();
  a.files = loaded.files;
  a.events = loaded.table.events;
  const CostTable& t = loaded.table;
  for (const auto& p : loaded.parts)
    for (const auto& w : p.warnings) a.warnings.push_back(w);
  // Each function belongs to the first block with a matching pattern, or to none (-1).
  std::vector<int> owner(t.functions.size(), -1);
  for (std::size_t f = 0; f < t.functions.size(); ++f)
    for (std::size_t b = 0; b < map.size() && owner[f] < 0; ++b)
      for (const auto& pat : map[b].patterns)
        if (glob_match(pat, t.functions[f].name)) {
          owner[f] = int(b);
          break;
        }
  const std::vector<Costs> incl = t.inclusive();
  const std::size_t ne = a.events.size();
  for (const auto& bp : map) a.blocks.push_back(BlockCosts{bp.id, bp.group, 0, {}, Costs(ne, 0), Costs(ne, 0), {}});
  a.harness.assign(ne, 0);
  for (auto& b : a.blocks) b.table.events = a.events;
  // net(E) = incl(E) − calls from E into other entry functions: nested blocks are not counted
  // twice (their costs go to their own block).
  std::vector<Costs> net(t.functions.size());
  for (std::size_t f = 0; f < t.functions.size(); ++f)
    if (owner[f] >= 0) net[f] = incl[f];
  for (const CallEdge& e : t.edges) {
    if (e.caller == e.callee || owner[e.caller] < 0 || owner[e.callee] < 0) continue;
    for (std::size_t i = 0; i < ne; ++i) net[e.caller][i] -= std::min(net[e.caller][i], e.inclusive[i]);
  }
  for (const CallEdge& e : t.edges)
    if (owner[e.callee] >= 0 && e.caller != e.callee && owner[e.caller] != owner[e.callee]) a.blocks[std::size_t(owner[e.callee])].invocations += e.count;
  for (std::size_t f = 0; f < t.functions.size(); ++f) {
    if (owner[f] < 0) continue;
    BlockCosts& b = a.blocks[std::size_t(owner[f])];
    const Function& fn = t.functions[f];
    std::size_t k = b.table.function_index(fn.object, fn.name, fn.file);
    b.table.functions[k].self = net[f];  // the entry's cost inside this block
    b.table.functions[k].calls = fn.calls;
    for (std::size_t i = 0; i < ne; ++i) b.events[i] += net[f][i];
  }
  a.total = t.self_total();
  a.unattributed.assign(ne, 0);
  for (std::size_t i = 0; i < ne; ++i) {
    std::uint64_t s = 0;
    for (const auto& b : a.blocks) s += b.events[i];
    a.unattributed[i] = a.total[i] > s ? a.total[i] - s : 0;
  }
  return a;
}

// ---------------------------------------------------------------------------------------------

void recompute_shares(Profile& p) {
  // Shares are of the algorithm's blocks; a harness I/O block's share is of everything collected
  // (algorithm + I/O), so that it says how much the harness cost without distorting the FBs'.
  std::map<std::string, std::uint64_t> total, all;
  for (const auto& [id, b] : p.blocks)
    for (const auto& [e, n] : b.events) {
      all[e] += n;
      if (!b.io) total[e] += n;
    }
  for (auto& [id, b] : p.blocks) {
    if (b.events.empty()) continue;
    json shares = json::object();
    for (const auto& [e, n] : b.events) shares[e] = pct(n, b.io ? all[e] : total[e]);
    b.extra.erase("shares_of_all");
    b.extra[b.io ? "shares_of_all" : "shares"] = shares;
    if (b.io) b.extra.erase("shares");
    json mr = json::object();
    const auto& m = b.events;
    if (has(m, "I1mr")) mr["I1"] = rate(ev(m, "I1mr"), ev(m, "Ir"));
    if (has(m, "D1mr")) mr["D1_read"] = rate(ev(m, "D1mr"), ev(m, "Dr"));
    if (has(m, "D1mw")) mr["D1_write"] = rate(ev(m, "D1mw"), ev(m, "Dw"));
    if (has(m, "DLmr")) mr["LL_read"] = rate(ev(m, "DLmr"), ev(m, "Dr"));
    if (has(m, "DLmw")) mr["LL_write"] = rate(ev(m, "DLmw"), ev(m, "Dw"));
    if (has(m, "ILmr")) mr["LL_instr"] = rate(ev(m, "ILmr"), ev(m, "Ir"));
    for (auto it = mr.begin(); it != mr.end();)  // -1: no accesses, no rate
      if (it.value().get<double>() < 0) it = mr.erase(it);
      else ++it;
    b.extra["miss_rates"] = mr;
  }
}

Profile to_profile(const Attribution& a, const std::map<std::string, std::string>& groups, json meta,
                   const std::set<std::string>& io_blocks) {
  Profile p;
  p.events = a.events;
  for (const auto& b : a.blocks) {
    BlockProfile bp;
    bp.io = io_blocks.count(b.id) > 0;
    auto g = groups.find(b.id);
    bp.group = g != groups.end() ? g->second : (b.group.empty() ? b.id : b.group);
    bp.events = event_map(a.events, b.events);
    bp.calls = b.invocations;
    const auto keys = function_keys(b.table);
    const auto incl = b.table.inclusive();
    json fcalls = json::object(), fincl = json::object();
    for (std::size_t f = 0; f < b.table.functions.size(); ++f) {
      if (f < b.excluded.size() && b.excluded[f]) continue;  // observer callbacks (harness)
      const Function& fn = b.table.functions[f];
      Costs self = reorder(fn.self, b.table.events, a.events);
      Costs inc = reorder(incl[f], b.table.events, a.events);
      bool any = std::any_of(inc.begin(), inc.end(), [](std::uint64_t x) { return x != 0; });
      if (!any) continue;  // on the call stack only (main, the executor loop)
      bp.functions[keys[f]] = event_map(a.events, self);
      fcalls[keys[f]] = fn.calls;
      fincl[keys[f]] = event_map(a.events, inc);
    }
    if (std::any_of(b.harness.begin(), b.harness.end(), [](std::uint64_t x) { return x != 0; }))
      bp.extra["harness_excluded"] = event_map(a.events, b.harness);
    bp.extra["function_calls"] = fcalls;
    bp.extra["function_inclusive"] = fincl;
    p.blocks[b.id] = std::move(bp);
  }
  recompute_shares(p);
  meta["attribution"] = a.method;
  meta["parts"] = a.parts;
  meta["files"] = a.files;
  meta["total"] = event_map(a.events, a.total);
  meta["unattributed"] = event_map(a.events, a.unattributed);
  meta["harness_excluded"] = event_map(a.events, a.harness);
  if (!a.warnings.empty()) meta["warnings"] = a.warnings;
  meta["definitions"] = {
      {"cpu_workload_pct", "share of Ir (instructions executed) over the algorithm's blocks (harness I/O blocks excluded)"},
      {"cache_reads_pct", "share of Dr (data reads) over the algorithm's blocks"},
      {"cache_writes_pct", "share of Dw (data writes) over the algorithm's blocks"},
      {"shares_of_all", "for harness I/O blocks (io): share of everything collected, algorithm and I/O together"},
      {"miss_rates", "D1_read = D1mr/Dr, D1_write = D1mw/Dw, LL_read = DLmr/Dr, LL_write = DLmw/Dw, I1 = I1mr/Ir, LL_instr = ILmr/Ir (%)"},
      {"functions", "self (exclusive) cost of each function inside the block; function_inclusive adds its callees"},
      {"calls", "block invocations (one callgrind part each) or calls into the block's entry functions"},
      {"harness_excluded", "cost of executor observer callbacks that ran while collection was on; taken out of the blocks"}};
  p.meta = std::move(meta);
  return p;
}

Profile merge_profiles(const std::vector<Profile>& profiles, const std::vector<std::string>& names) {
  Profile out;
  json sources = json::array();
  std::int64_t frames = 0;
  bool all_frames = true;
  for (std::size_t k = 0; k < profiles.size(); ++k) {
    const Profile& p = profiles[k];
    add_events(out.events, p.events);
    sources.push_back({{"file", k < names.size() ? names[k] : std::to_string(k)}, {"meta", p.meta}});
    if (p.meta.contains("frames") && p.meta["frames"].is_number_integer()) frames += p.meta["frames"].get<std::int64_t>();
    else all_frames = false;
    for (const auto& [id, b] : p.blocks) {
      auto [it, inserted] = out.blocks.try_emplace(id);
      BlockProfile& m = it->second;
      if (m.group.empty()) m.group = b.group;
      for (const auto& [e, n] : b.events) m.events[e] += n;
      for (const auto& [f, evs] : b.functions)
        for (const auto& [e, n] : evs) m.functions[f][e] += n;
      m.calls += b.calls;
      m.io = m.io || b.io;
      if (inserted) m.activation = b.activation;
      // Pooled mean and standard deviation of the measured times.
      for (const auto& [kind, t] : b.time_ms) {
        auto [ti, fresh] = m.time_ms.try_emplace(kind, t);
        if (fresh) continue;
        TimeEstimate& a = ti->second;
        const double n1 = double(a.n), n2 = double(t.n), n = n1 + n2;
        if (n <= 0) continue;
        const double mean = (n1 * a.mean + n2 * t.mean) / n;
        const double ss = (n1 > 1 ? (n1 - 1) * a.std * a.std : 0) + (n2 > 1 ? (n2 - 1) * t.std * t.std : 0) +
                          n1 * (a.mean - mean) * (a.mean - mean) + n2 * (t.mean - mean) * (t.mean - mean);
        a.mean = mean;
        a.std = n > 1 ? std::sqrt(ss / (n - 1)) : 0;
        a.n = std::size_t(n);
        a.detail = json::object();  // medians and percentiles cannot be pooled
        a.estimated = a.estimated || t.estimated;
      }
      for (const char* key : {"function_calls"})
        if (b.extra.contains(key))
          for (auto f = b.extra[key].begin(); f != b.extra[key].end(); ++f) {
            std::uint64_t prev = m.extra.contains(key) && m.extra[key].contains(f.key()) ? m.extra[key][f.key()].get<std::uint64_t>() : 0;
            m.extra[key][f.key()] = prev + f.value().get<std::uint64_t>();
          }
      if (b.extra.contains("function_inclusive"))
        for (auto f = b.extra["function_inclusive"].begin(); f != b.extra["function_inclusive"].end(); ++f)
          for (auto e = f.value().begin(); e != f.value().end(); ++e) {
            json& slot = m.extra["function_inclusive"][f.key()][e.key()];
            slot = (slot.is_number() ? slot.get<std::uint64_t>() : 0) + e.value().get<std::uint64_t>();
          }
    }
  }
  recompute_shares(out);
  out.meta = {{"merged", true}, {"sources", sources}};
  if (all_frames && !profiles.empty()) out.meta["frames"] = frames;
  std::set<std::string> datasets;
  for (const auto& p : profiles)
    if (p.meta.contains("dataset") && p.meta["dataset"].is_string()) datasets.insert(p.meta["dataset"].get<std::string>());
  out.meta["datasets"] = std::vector<std::string>(datasets.begin(), datasets.end());
  return out;
}

// ---------------------------------------------------------------------------------------------

Table1 table1(const Profile& p, const std::string& where) {
  Table1 t;
  std::vector<std::string> group_order;
  std::map<std::string, TableRow> groups;
  for (const auto& [id, b] : p.blocks) {
    if (!has(b.events, "Ir")) throw InputError(where + ": blocks." + id + ".events", "no Ir", "callgrind events (a profile written by `adequa profile`)");
    TableRow r;
    r.name = id;
    r.group = b.group.empty() ? id : b.group;
    r.ir = ev(b.events, "Ir");
    r.dr = ev(b.events, "Dr");
    r.dw = ev(b.events, "Dw");
    r.invocations = b.calls;
    const auto& m = b.events;
    if (has(m, "D1mr")) r.d1_read_miss = rate(ev(m, "D1mr"), r.dr);
    if (has(m, "D1mw")) r.d1_write_miss = rate(ev(m, "D1mw"), r.dw);
    if (has(m, "DLmr")) r.ll_miss = rate(ev(m, "DLmr") + ev(m, "DLmw"), r.dr + r.dw);
    if (has(m, "I1mr")) r.i1_miss = rate(ev(m, "I1mr"), r.ir);
    if (b.io) {
      t.io.push_back(r);
      continue;
    }
    t.total_ir += r.ir;
    t.total_dr += r.dr;
    t.total_dw += r.dw;
    t.blocks.push_back(r);
    if (!groups.count(r.group)) group_order.push_back(r.group);
    TableRow& g = groups[r.group];
    g.name = g.group = r.group;
    g.is_group = true;
    g.ir += r.ir;
    g.dr += r.dr;
    g.dw += r.dw;
    g.invocations += r.invocations;
    // group miss counts, kept in the rate fields as raw sums until the end
    auto add = [](double& acc, std::uint64_t x) { acc = (acc < 0 ? 0 : acc) + double(x); };
    if (has(m, "D1mr")) add(g.d1_read_miss, ev(m, "D1mr"));
    if (has(m, "D1mw")) add(g.d1_write_miss, ev(m, "D1mw"));
    if (has(m, "DLmr")) add(g.ll_miss, ev(m, "DLmr") + ev(m, "DLmw"));
    if (has(m, "I1mr")) add(g.i1_miss, ev(m, "I1mr"));
  }
  for (const auto& name : group_order) {
    TableRow g = groups[name];
    auto fin = [](double& v, std::uint64_t acc) { v = v < 0 ? -1 : (acc ? 100.0 * v / double(acc) : -1); };
    fin(g.d1_read_miss, g.dr);
    fin(g.d1_write_miss, g.dw);
    fin(g.ll_miss, g.dr + g.dw);
    fin(g.i1_miss, g.ir);
    t.groups.push_back(g);
  }
  for (auto* rows : {&t.blocks, &t.groups}) {
    std::vector<double> c, r, w;
    for (const auto& row : *rows) {
      c.push_back(pct(row.ir, t.total_ir));
      r.push_back(pct(row.dr, t.total_dr));
      w.push_back(pct(row.dw, t.total_dw));
    }
    c = round_to_100(c);
    r = round_to_100(r);
    w = round_to_100(w);
    for (std::size_t i = 0; i < rows->size(); ++i) {
      (*rows)[i].cpu_pct = c[i];
      (*rows)[i].reads_pct = r[i];
      (*rows)[i].writes_pct = w[i];
    }
  }
  // I/O rows: share of everything collected (algorithm + I/O), not rounded to a sum.
  std::uint64_t all_ir = t.total_ir, all_dr = t.total_dr, all_dw = t.total_dw;
  for (const auto& r : t.io) {
    all_ir += r.ir;
    all_dr += r.dr;
    all_dw += r.dw;
  }
  for (auto& r : t.io) {
    r.cpu_pct = pct(r.ir, all_ir);
    r.reads_pct = pct(r.dr, all_dr);
    r.writes_pct = pct(r.dw, all_dw);
  }
  return t;
}

static std::string rate_cell(double v) { return v < 0 ? "–" : fmt::format("{:.2f}", v); }

std::string table1_markdown(const Table1& t, const std::string& title) {
  std::string s = "# " + title + "\n\n";
  auto rows = [&](const std::vector<TableRow>& rs, bool groups) {
    s += groups ? "| FB group | blocks | CPU workload % | cache memory reads % | cache memory writes % | D1 read miss % | D1 write miss % | LL data miss % | I1 miss % | Ir |\n"
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
                : "| FB | group | CPU workload % | cache memory reads % | cache memory writes % | D1 read miss % | D1 write miss % | LL data miss % | I1 miss % | Ir | invocations |\n"
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    double sc = 0, sr = 0, sw = 0;
    for (const auto& r : rs) {
      std::string second = r.group;
      if (groups) {
        second.clear();
        for (const auto& b : t.blocks)
          if (b.group == r.name) second += (second.empty() ? "" : ", ") + b.name;
      }
      s += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {} | {} | {} | {} | {} |", r.name, second, r.cpu_pct, r.reads_pct, r.writes_pct,
                       rate_cell(r.d1_read_miss), rate_cell(r.d1_write_miss), rate_cell(r.ll_miss), rate_cell(r.i1_miss), r.ir);
      if (!groups) s += fmt::format(" {} |", r.invocations);
      s += "\n";
      sc += r.cpu_pct;
      sr += r.reads_pct;
      sw += r.writes_pct;
    }
    s += fmt::format("| **total** | | {:.2f} | {:.2f} | {:.2f} | | | | | {} |{}\n\n", sc, sr, sw, t.total_ir, groups ? "" : " |");
  };
  s += "## Per functional block\n\n";
  rows(t.blocks, false);
  s += "## Per group\n\n";
  rows(t.groups, true);
  if (!t.io.empty()) {
    s += "## Harness I/O (not part of the algorithm; outside the shares above)\n\n"
         "| block | role | share of all collected Ir % | Dr % | Dw % | Ir | invocations |\n|---|---|---:|---:|---:|---:|---:|\n";
    for (const auto& r : t.io)
      s += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {} | {} |\n", r.name, r.group, r.cpu_pct, r.reads_pct, r.writes_pct, r.ir, r.invocations);
    s += "\n";
  }
  s += "Definitions (callgrind `--cache-sim=yes`, collection on only inside blocks): CPU workload % = the block's share of Ir "
       "(instructions executed); cache memory reads % = share of Dr (data reads); cache memory writes % = share of Dw (data "
       "writes). Shares are of the sum over the algorithm's blocks (harness I/O blocks — dataset reading, output collection — are listed apart), rounded so that each column adds to 100.00. Miss rates: D1 read = "
       "D1mr/Dr, D1 write = D1mw/Dw, LL data = (DLmr+DLmw)/(Dr+Dw), I1 = I1mr/Ir. The paper's exact definitions are unverified "
       "(callgrind-format.md §0).\n";
  return s;
}

std::string table1_csv(const Table1& t) {
  std::string s = "kind,name,group,cpu_workload_pct,cache_reads_pct,cache_writes_pct,d1_read_miss_pct,d1_write_miss_pct,ll_data_miss_pct,i1_miss_pct,Ir,Dr,Dw,invocations\n";
  auto csvq = [](const std::string& v) {
    if (v.find_first_of(",\"\n") == std::string::npos) return v;
    std::string q = "\"";
    for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  auto num = [](double v) { return v < 0 ? std::string() : fmt::format("{:.4f}", v); };
  for (const auto* rows : {&t.blocks, &t.groups, &t.io})
    for (const auto& r : *rows)
      s += fmt::format("{},{},{},{:.2f},{:.2f},{:.2f},{},{},{},{},{},{},{},{}\n", r.is_group ? "group" : (rows == &t.io ? "io" : "block"), csvq(r.name), csvq(r.group),
                       r.cpu_pct, r.reads_pct, r.writes_pct, num(r.d1_read_miss), num(r.d1_write_miss), num(r.ll_miss), num(r.i1_miss), r.ir, r.dr,
                       r.dw, r.invocations);
  return s;
}

json table1_json(const Table1& t) {
  auto row = [](const TableRow& r) {
    json j = {{"name", r.name}, {"group", r.group}, {"cpu_workload_pct", r.cpu_pct}, {"cache_reads_pct", r.reads_pct},
              {"cache_writes_pct", r.writes_pct}, {"Ir", r.ir}, {"Dr", r.dr}, {"Dw", r.dw}, {"invocations", r.invocations}};
    if (r.d1_read_miss >= 0) j["d1_read_miss_pct"] = r.d1_read_miss;
    if (r.d1_write_miss >= 0) j["d1_write_miss_pct"] = r.d1_write_miss;
    if (r.ll_miss >= 0) j["ll_data_miss_pct"] = r.ll_miss;
    if (r.i1_miss >= 0) j["i1_miss_pct"] = r.i1_miss;
    return j;
  };
  json j = {{"format", "adequa.table1/1"}, {"blocks", json::array()}, {"groups", json::array()}};
  for (const auto& r : t.blocks) j["blocks"].push_back(row(r));
  for (const auto& r : t.groups) j["groups"].push_back(row(r));
  j["io"] = json::array();  // harness I/O blocks: shares of everything collected
  for (const auto& r : t.io) j["io"].push_back(row(r));
  return j;
}

// ---------------------------------------------------------------------------------------------

namespace {
std::vector<std::size_t> sorted_functions(const CostTable& t, const std::vector<Costs>& incl) {
  std::vector<std::size_t> order(t.functions.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    std::uint64_t ia = incl[a].empty() ? 0 : incl[a][0], ib = incl[b].empty() ? 0 : incl[b][0];
    if (ia != ib) return ia > ib;
    std::uint64_t sa = t.functions[a].self.empty() ? 0 : t.functions[a].self[0], sb = t.functions[b].self.empty() ? 0 : t.functions[b].self[0];
    if (sa != sb) return sa > sb;
    return t.functions[a].name < t.functions[b].name;
  });
  return order;
}
}  // namespace

json functions_json(const Loaded& L) {
  const CostTable& t = L.table;
  const auto incl = t.inclusive();
  json j = {{"format", "adequa.callgrind-functions/1"}, {"events", t.events}, {"totals", event_map(t.events, t.self_total())}, {"files", L.files},
            {"parts", L.parts.size()}, {"functions", json::array()}};
  for (std::size_t f : sorted_functions(t, incl)) {
    const Function& fn = t.functions[f];
    json e = {{"name", fn.name}, {"file", fn.file}, {"object", fn.object}, {"self", event_map(t.events, fn.self)},
              {"inclusive", event_map(t.events, incl[f])}, {"calls", fn.calls}};
    if (fn.recursive_calls) e["recursive_calls"] = fn.recursive_calls;
    if (!fn.decorated.empty()) e["decorated"] = fn.decorated;
    j["functions"].push_back(std::move(e));
  }
  return j;
}

std::string functions_text(const Loaded& L, std::size_t limit) {
  const CostTable& t = L.table;
  const auto incl = t.inclusive();
  const Costs tot = t.self_total();
  std::string s;
  s += "events: ";
  for (const auto& e : t.events) s += e + " ";
  s += "\ntotals: ";
  for (auto x : tot) s += std::to_string(x) + " ";
  s += fmt::format("\n{} function(s) in {} part(s) of {} file(s)\n\n", t.functions.size(), L.parts.size(), L.files.size());
  std::string head;
  for (const auto& e : t.events) head += fmt::format("{:>14}", "self " + e);
  for (const auto& e : t.events) head += fmt::format("{:>14}", "incl " + e);
  s += head + fmt::format("{:>10}  function (file, object)\n", "calls");
  std::size_t n = 0;
  for (std::size_t f : sorted_functions(t, incl)) {
    if (limit && n++ >= limit) break;
    const Function& fn = t.functions[f];
    std::string line;
    for (auto x : fn.self) line += fmt::format("{:>14}", x);
    for (auto x : incl[f]) line += fmt::format("{:>14}", x);
    s += line + fmt::format("{:>10}  {} ({}, {})\n", fn.calls, fn.name, fn.file, fn.object);
  }
  return s;
}

}  // namespace adequa::callgrind
