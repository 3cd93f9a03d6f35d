#include "partitioner/cost/problem.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <nlopt.hpp>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::partition {

double Problem::min_w(int b) const {
  double m = kInf;
  for (double x : w[b]) m = std::min(m, x);
  return m;
}

int Problem::unit_index(const std::string& id) const {
  for (int u = 0; u < num_units(); ++u)
    if (units[u].id == id) return u;
  return -1;
}

int Problem::block_index(const std::string& id) const {
  for (int b = 0; b < num_blocks(); ++b)
    if (blocks[b] == id) return b;
  return -1;
}

std::vector<int> Problem::symmetry_groups() const {
  std::vector<int> g(units.size());
  for (int u = 0; u < num_units(); ++u) {
    g[u] = u;
    for (int v = 0; v < u; ++v) {
      const auto &a = units[u], &b = units[v];
      if (g[v] != v || a.kind != b.kind || a.space != b.space || a.power_active_w != b.power_active_w ||
          a.power_idle_w != b.power_idle_w)
        continue;
      bool same = true;
      for (int i = 0; i < num_blocks() && same; ++i)
        same = w[i][u] == w[i][v] && split[i][u].host_unit < 0 && split[i][v].host_unit < 0;
      if (same) {
        g[u] = v;
        break;
      }
    }
  }
  return g;
}

static bool host_kind(const std::string& k) { return k == "cpu" || k == "cpu_pool"; }

std::map<std::string, double> fit_ms_per_instruction(const Profile& prof) {
  // Least squares through the origin, t = a * Ir, one factor per host unit kind (§9.6). Written
  // as the normal equation of a one-column Eigen system so that a memory-miss column can be added.
  std::map<std::string, std::vector<std::pair<double, double>>> samples;
  for (const auto& [id, bp] : prof.blocks) {
    auto ir = bp.events.find("Ir");
    if (ir == bp.events.end() || ir->second == 0) continue;
    for (const auto& [kind, t] : bp.time_ms)
      if (host_kind(kind) && !t.estimated) samples[kind].push_back({double(ir->second), t.mean});
  }
  std::map<std::string, double> out;
  for (const auto& [kind, s] : samples) {
    Eigen::MatrixXd A(s.size(), 1);
    Eigen::VectorXd y(s.size());
    for (std::size_t i = 0; i < s.size(); ++i) {
      A(Eigen::Index(i), 0) = s[i].first;
      y(Eigen::Index(i)) = s[i].second;
    }
    Eigen::VectorXd a = A.colPivHouseholderQr().solve(y);
    if (a(0) > 0) out[kind] = a(0);
  }
  return out;
}

std::pair<double, double> optimise_split(double c, double g, double L, double tau) {
  auto t = [&](double f) { return std::max((1 - f) * c, L + f * (g + tau)); };
  // t(f) is convex and piecewise linear; NLopt's bounded derivative-free COBYLA finds the kink.
  struct Ctx {
    double c, g, L, tau;
  } ctx{c, g, L, tau};
  nlopt::opt opt(nlopt::LN_COBYLA, 1);
  opt.set_lower_bounds(std::vector<double>{0.0});
  opt.set_upper_bounds(std::vector<double>{1.0});
  opt.set_min_objective(
      [](unsigned, const double* x, double*, void* data) {
        auto* k = static_cast<Ctx*>(data);
        return std::max((1 - x[0]) * k->c, k->L + x[0] * (k->g + k->tau));
      },
      &ctx);
  opt.set_xtol_abs(1e-10);
  opt.set_maxeval(500);
  std::vector<double> x{0.5};
  double best = t(0.5);
  try {
    opt.optimize(x, best);
  } catch (const std::exception&) {
    // NLopt's roundoff-limited exit still leaves its best point in x.
  }
  double f = std::clamp(x[0], 0.0, 1.0);
  // The end points are always candidates (f = 0: no split).
  double tf = t(f);
  if (t(0) <= tf) f = 0, tf = t(0);
  if (t(1) < tf) f = 1, tf = t(1);
  return {f, tf};
}

static std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "(none)" : s;
}

Problem build_problem(const Graph& g, const Profile& prof, const Platform& plat, const BuildOptions& opt) {
  Problem p;
  p.name = g.name;
  g.validate(opt.graph_where);
  if (plat.units.empty()) throw InputError(opt.platform_where + ": units", "no units", "at least one unit");
  // Memory spaces and their links: a unit whose space has no link to another space can never
  // receive or send data, so say which unit.
  p.spaces = plat.memory_spaces();
  int S = int(p.spaces.size());
  auto space_index = [&](const std::string& m) {
    return int(std::find(p.spaces.begin(), p.spaces.end(), m) - p.spaces.begin());
  };
  p.latency_ms.assign(S, std::vector<double>(S, 0));
  p.ms_per_byte.assign(S, std::vector<double>(S, 0));
  for (std::size_t ui = 0; ui < plat.units.size(); ++ui) {
    const auto& u = plat.units[ui];
    PUnit pu{u.id, u.kind, u.memory, space_index(u.memory), u.power_active_w, u.power_idle_w};
    if (pu.power_active_w < 0 || pu.power_idle_w < 0)
      throw InputError(fmt::format("{}: units[{}].power_w", opt.platform_where, ui), "a negative power for unit \"" + u.id + "\"", "watts >= 0");
    for (const auto& other : p.spaces) {
      if (other == u.memory) continue;
      for (int dir = 0; dir < 2; ++dir) {
        const std::string& a = dir ? other : u.memory;
        const std::string& b = dir ? u.memory : other;
        const LinkSpec* l = plat.link(a, b);
        if (!l)
          throw InputError(fmt::format("{}: units[{}]", opt.platform_where, ui),
                           "unit \"" + u.id + "\" in memory space \"" + u.memory + "\" with no link from \"" + a + "\" to \"" + b + "\"",
                           "a link (latency_us, bandwidth_gbps) each way between its memory space and every other");
        if (!(l->bandwidth_gbps > 0) || l->latency_us < 0)
          throw InputError(opt.platform_where + ": links", "link " + a + " -> " + b + " with a bad latency or bandwidth", "latency_us >= 0, bandwidth_gbps > 0");
        int sa = space_index(a), sb = space_index(b);
        p.latency_ms[sa][sb] = l->latency_us * 1e-3;
        p.ms_per_byte[sa][sb] = 1e3 / (l->bandwidth_gbps * 1e9);
      }
    }
    p.units.push_back(pu);
  }
  int U = p.num_units();

  // Graph and profile must name the same blocks.
  for (const auto& b : g.blocks)
    if (!prof.blocks.count(b.id))
      throw InputError(opt.profile_where + ": blocks", "no entry for block \"" + b.id + "\" of the graph",
                       "a profile entry (time_ms or events) for every block of the graph");
  for (const auto& [id, bp] : prof.blocks)
    if (!g.find(id))
      throw InputError(opt.profile_where + ": blocks." + id, "block \"" + id + "\", which the graph does not have",
                       "only blocks of the graph (" + std::to_string(g.blocks.size()) + " blocks)");

  auto factors = opt.estimate_from_events ? fit_ms_per_instruction(prof) : std::map<std::string, double>{};
  for (const auto& [kind, a] : factors)
    p.notes.push_back(fmt::format("estimate: kind {} fitted at {:.4g} ns per instruction (Ir) on the blocks timed on it", kind, a * 1e6));

  int B = int(g.blocks.size());
  p.w.assign(B, std::vector<double>(U, kInf));
  p.estimated.assign(B, std::vector<bool>(U, false));
  p.split.assign(B, std::vector<SplitChoice>(U));
  std::vector<std::string> plat_kinds;
  for (const auto& u : p.units)
    if (std::find(plat_kinds.begin(), plat_kinds.end(), u.kind) == plat_kinds.end()) plat_kinds.push_back(u.kind);
  for (int i = 0; i < B; ++i) {
    const BlockSpec& bs = g.blocks[i];
    const BlockProfile& bp = prof.blocks.at(bs.id);
    p.blocks.push_back(bs.id);
    p.groups.push_back(bs.group);
    std::string w = opt.profile_where + ": blocks." + bs.id + ".time_ms";
    if (bp.time_ms.empty() && !bp.events.count("Ir"))
      throw InputError(w, "no time for any unit kind and no Ir count", "a time_ms entry per unit kind the block runs on");
    for (const auto& [kind, t] : bp.time_ms)
      if (!(t.mean >= 0) || !std::isfinite(t.mean))
        throw InputError(w + "." + kind, fmt::format("{}", t.mean), "a time in ms >= 0");
    double alpha = bp.activation != 1.0 ? bp.activation : bs.activation;
    if (!(alpha > 0 && alpha <= 1))
      throw InputError(opt.profile_where + ": blocks." + bs.id + ".activation", fmt::format("{}", alpha), "a fraction in (0, 1]");
    p.activation.push_back(alpha);
    for (int u = 0; u < U; ++u) {
      const std::string& kind = p.units[u].kind;
      if (!bs.has_kind(kind)) continue;
      auto it = bp.time_ms.find(kind);
      if (it != bp.time_ms.end()) {
        p.w[i][u] = it->second.mean;
        p.estimated[i][u] = it->second.estimated;
      } else if (auto f = factors.find(kind); f != factors.end() && bp.events.count("Ir")) {
        p.w[i][u] = f->second * double(bp.events.at("Ir"));
        p.estimated[i][u] = true;
      }
    }
    bool any = false;
    for (int u = 0; u < U; ++u) any = any || p.w[i][u] < kInf;
    if (!any) {
      std::vector<std::string> timed;
      for (const auto& [k, t] : bp.time_ms) timed.push_back(k);
      throw InputError(opt.graph_where + ": block " + bs.id,
                       "no unit of the platform can run it (implements " + join(bs.kinds) + "; profile times for " + join(timed) +
                           "; platform unit kinds " + join(plat_kinds) + ")",
                       "a platform unit whose kind the block implements and has a time for");
    }
  }
  for (int i = 0; i < B; ++i)
    for (int u = 0; u < U; ++u)
      if (p.estimated[i][u])
        p.notes.push_back(fmt::format("estimate: {} on {} ({}) = {:.4g} ms from callgrind events, not measured", p.blocks[i],
                                      p.units[u].id, p.units[u].kind, p.w[i][u]));

  // Forbids and pins restrict the candidate units (§5).
  for (const auto& [blk, unit] : opt.forbids) {
    std::string w = "--forbid " + blk + "=" + unit;
    int i = p.block_index(blk), u = p.unit_index(unit);
    if (i < 0) throw InputError(w, "unknown block \"" + blk + "\"", "a block of the graph");
    if (u < 0) throw InputError(w, "unknown unit \"" + unit + "\"", "a unit of the platform");
    p.w[i][u] = kInf;
    bool any = false;
    for (int v = 0; v < U; ++v) any = any || p.w[i][v] < kInf;
    if (!any) throw InputError(w, "block \"" + blk + "\" left with no unit that can run it", "at least one allowed unit per block");
  }
  for (const auto& [blk, unit] : opt.pins) {
    std::string w = "--pin " + blk + "=" + unit;
    int i = p.block_index(blk), u = p.unit_index(unit);
    if (i < 0) throw InputError(w, "unknown block \"" + blk + "\"", "a block of the graph");
    if (u < 0) throw InputError(w, "unknown unit \"" + unit + "\"", "a unit of the platform");
    if (p.w[i][u] == kInf)
      throw InputError(w, "unit \"" + unit + "\" (kind " + p.units[u].kind + "), which cannot run block \"" + blk + "\" (or it is forbidden)",
                       "a unit whose kind the block implements and has a time for");
    for (int v = 0; v < U; ++v)
      if (v != u) p.w[i][v] = kInf;
  }

  // Buffers: one per (producing block, port).
  std::map<std::pair<std::string, std::string>, int> buf_of;
  for (const auto& e : g.edges) {
    auto key = std::make_pair(e.from, e.port);
    auto it = buf_of.find(key);
    int b;
    if (it == buf_of.end()) {
      b = int(p.buffers.size());
      buf_of[key] = b;
      PBuffer pb;
      pb.producer = int(g.index_of(e.from));
      pb.port = e.port;
      pb.bytes = e.bytes;
      pb.name = e.from + "." + e.port;
      p.buffers.push_back(pb);
    } else {
      b = it->second;
      // Edges leaving one port carry the same data; keep the largest declared size.
      p.buffers[b].bytes = std::max(p.buffers[b].bytes, e.bytes);
    }
    int to = int(g.index_of(e.to));
    auto& list = e.delay == 0 ? p.buffers[b].consumers : p.buffers[b].delayed_consumers;
    if (std::find(list.begin(), list.end(), to) == list.end()) list.push_back(to);
    if (e.delay > 0) p.recurrences.push_back({p.buffers[b].producer, to, e.delay, b});
  }
  p.in_buffers.assign(B, {});
  p.out_buffers.assign(B, {});
  p.preds.assign(B, {});
  p.succs.assign(B, {});
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    auto& pb = p.buffers[b];
    std::sort(pb.consumers.begin(), pb.consumers.end());
    std::sort(pb.delayed_consumers.begin(), pb.delayed_consumers.end());
    p.out_buffers[pb.producer].push_back(b);
    for (int c : pb.consumers) {
      p.in_buffers[c].push_back(b);
      p.preds[c].push_back(pb.producer);
      p.succs[pb.producer].push_back(c);
    }
  }
  for (int i = 0; i < B; ++i) {
    for (auto* v : {&p.preds[i], &p.succs[i]}) {
      std::sort(v->begin(), v->end());
      v->erase(std::unique(v->begin(), v->end()), v->end());
    }
  }
  for (std::size_t i : g.topological_order()) p.topo.push_back(int(i));

  // Split blocks (§6.5): a host unit may hand a fraction f of the items to an accelerator;
  // its time becomes t(f*). The search then sees the better of split and
  // unsplit as that unit's cost.
  if (opt.split) {
    for (int i = 0; i < B; ++i) {
      if (!g.blocks[i].splittable) continue;
      std::uint64_t in_bytes = 0, out_bytes = 0;
      for (int b : p.in_buffers[i]) in_bytes += p.buffers[b].bytes;
      for (int b : p.out_buffers[i]) out_bytes += p.buffers[b].bytes;
      for (int u = 0; u < U; ++u) {
        if (!host_kind(p.units[u].kind) || p.w[i][u] == kInf) continue;
        SplitChoice best;
        double best_t = p.w[i][u];
        for (int a = 0; a < U; ++a) {
          // Any accelerator (a unit of a non-host kind); in the same memory space (unified
          // memory) the copies cost nothing, so L = tau = 0.
          if (a == u || host_kind(p.units[a].kind) || p.w[i][a] == kInf) continue;
          int su = p.units[u].space, sa = p.units[a].space;
          double L = p.latency_ms[su][sa] + p.latency_ms[sa][su];
          double tau = double(in_bytes) * p.ms_per_byte[su][sa] + double(out_bytes) * p.ms_per_byte[sa][su];
          auto [f, t] = optimise_split(p.w[i][u], p.w[i][a], L, tau);
          if (f > 0 && t < best_t - 1e-12) {
            best_t = t;
            best = {u, a, f, t, p.w[i][u]};
          }
        }
        if (best.host_unit >= 0) {
          p.notes.push_back(fmt::format("split: {} on {} hands {:.1f} % of its items to {}: {:.4g} ms instead of {:.4g} ms (§6.5, "
                                        "the accelerator's share is not reserved on its timeline)",
                                        p.blocks[i], p.units[u].id, 100 * best.fraction, p.units[best.accel_unit].id, best_t, p.w[i][u]));
          p.w[i][u] = best_t;
          p.split[i][u] = best;
        }
      }
    }
  }
  for (int i = 0; i < B; ++i)
    if (p.activation[i] < 1.0)
      p.notes.push_back(fmt::format("activation: {} runs on {:.3g} of frames (expected costs scale by it)", p.blocks[i], p.activation[i]));
  return p;
}

StgInstance parse_stg(const std::string& text, const std::string& where, int cores) {
  if (cores < 1) throw InputError("--cores", std::to_string(cores), "at least one core");
  StgInstance inst;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  long long n = -1;
  struct Task {
    long long id, cost;
    std::vector<long long> preds;
  };
  std::vector<Task> tasks;
  while (std::getline(in, line)) {
    ++lineno;
    auto hash = line.find('#');
    if (hash != std::string::npos) {
      if (n >= 0 && (long long)tasks.size() == n + 2) break;  // trailing comment section
      line = line.substr(0, hash);
    }
    std::istringstream ls(line);
    std::vector<long long> nums;
    std::string tok;
    while (ls >> tok) {
      try {
        std::size_t pos = 0;
        long long v = std::stoll(tok, &pos);
        if (pos != tok.size()) throw std::invalid_argument(tok);
        nums.push_back(v);
      } catch (const std::exception&) {
        throw InputError(fmt::format("{}:{}", where, lineno), "\"" + tok + "\"", "an integer");
      }
    }
    if (nums.empty()) continue;
    if (n < 0) {
      // Bounded so that n + 2 below cannot overflow (found by fuzz_stg: "9223372036854775807").
      if (nums.size() != 1 || nums[0] < 1 || nums[0] > 100'000'000)
        throw InputError(fmt::format("{}:{}", where, lineno), "\"" + line + "\"", "the task count (1 to 100000000)");
      n = nums[0];
      continue;
    }
    if ((long long)tasks.size() == n + 2) break;
    // nums.size() - 3, not 3 + count: a count near 2^63 must not overflow (found by fuzz_stg).
    if (nums.size() < 3 || nums[2] < 0 || nums[2] != (long long)nums.size() - 3)
      throw InputError(fmt::format("{}:{}", where, lineno), "\"" + line + "\"", "task id, cost, predecessor count, then that many predecessors");
    if (nums[0] != (long long)tasks.size())
      throw InputError(fmt::format("{}:{}", where, lineno), fmt::format("task id {}", nums[0]), fmt::format("task id {}", tasks.size()));
    if (nums[1] < 0) throw InputError(fmt::format("{}:{}", where, lineno), fmt::format("cost {}", nums[1]), "a cost >= 0");
    Task t{nums[0], nums[1], {}};
    for (std::size_t k = 3; k < nums.size(); ++k) {
      if (nums[k] < 0 || nums[k] >= nums[0])
        throw InputError(fmt::format("{}:{}", where, lineno), fmt::format("predecessor {}", nums[k]), "an earlier task id");
      t.preds.push_back(nums[k]);
    }
    tasks.push_back(std::move(t));
  }
  if (n < 0) throw InputError(where, "no task count", "an STG file");
  if ((long long)tasks.size() != n + 2)
    throw InputError(where, fmt::format("{} task lines", tasks.size()), fmt::format("{} task lines (n + 2 with the dummy entry and exit)", n + 2));
  inst.graph.name = std::filesystem::path(where).stem().string();
  for (const auto& t : tasks) {
    BlockSpec b;
    b.id = "T" + std::to_string(t.id);
    b.kinds = {"cpu"};
    inst.graph.add_block(b);
    BlockProfile bp;
    TimeEstimate te;
    te.mean = double(t.cost);
    te.n = 1;
    bp.time_ms["cpu"] = te;
    inst.profile.blocks[b.id] = bp;
  }
  for (const auto& t : tasks)
    for (long long pr : t.preds) {
      EdgeSpec e;
      e.from = "T" + std::to_string(pr);
      e.port = "out";
      e.to = "T" + std::to_string(t.id);
      e.to_port = "in" + std::to_string(pr);
      inst.graph.edges.push_back(e);
    }
  inst.profile.meta = {{"source", "STG " + where}, {"unit", "STG cost units read as ms"}};
  inst.platform.name = fmt::format("stg-{}-cores", cores);
  for (int c = 0; c < cores; ++c) inst.platform.units.push_back({"cpu" + std::to_string(c), "cpu", "host", 1, 0, 0, json::object()});
  return inst;
}

StgInstance load_stg(const std::string& path, int cores) { return parse_stg(read_text_file(path), path, cores); }

}  // namespace adequa::partition
