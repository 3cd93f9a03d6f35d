// adequa validate: fit the model on the single-kind mappings, then predict and measure every
// feasible mapping (or an even sample of them) and compare (validate.hpp).
#include "harness/report/validate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <set>

#include <fmt/format.h>

#include "harness/exec/session.hpp"
#include "harness/graph/graph.hpp"
#include "harness/model/profile.hpp"
#include "harness/report/callgrind_profile.hpp"
#include "harness/report/internal.hpp"
#include "harness/report/records.hpp"
#include "harness/report/tables.hpp"
#include "harness/util/machine.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"
#include "harness/util/signal.hpp"
#include "harness/util/stats.hpp"
#include "partitioner/cost/problem.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

// ---- statistics ------------------------------------------------------------------------------

std::vector<double> average_ranks(const std::vector<double>& xs) {
  std::vector<std::size_t> idx(xs.size());
  std::iota(idx.begin(), idx.end(), std::size_t(0));
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return xs[a] < xs[b]; });
  std::vector<double> r(xs.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && xs[idx[j + 1]] == xs[idx[i]]) ++j;
    double mean_rank = (double(i) + double(j)) / 2.0 + 1.0;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = mean_rank;
    i = j + 1;
  }
  return r;
}

namespace {
double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= double(n);
  my /= double(n);
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0 || syy <= 0) return std::nan("");
  return sxy / std::sqrt(sxx * syy);
}
}  // namespace

double spearman_rho(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.size() < 2) return std::nan("");
  return pearson(average_ranks(x), average_ranks(y));
}

double kendall_tau_b(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  if (y.size() != n || n < 2) return std::nan("");
  double concordant = 0, discordant = 0, ties_x = 0, ties_y = 0;  // ties_x: pairs tied in x (whatever y)
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      double dx = x[i] - x[j], dy = y[i] - y[j];
      if (dx == 0) ties_x += 1;
      if (dy == 0) ties_y += 1;
      if (dx == 0 || dy == 0) continue;
      ((dx > 0) == (dy > 0) ? concordant : discordant) += 1;
    }
  const double n0 = double(n) * double(n - 1) / 2;
  const double den = std::sqrt((n0 - ties_x) * (n0 - ties_y));
  if (den <= 0) return std::nan("");
  return (concordant - discordant) / den;
}

double mape_pct(const std::vector<double>& predicted, const std::vector<double>& measured) {
  double s = 0;
  int n = 0;
  for (std::size_t i = 0; i < std::min(predicted.size(), measured.size()); ++i) {
    if (!(measured[i] > 0) || !std::isfinite(predicted[i])) continue;
    s += std::abs(predicted[i] - measured[i]) / measured[i];
    ++n;
  }
  return n ? s / n * 100 : std::nan("");
}

double regret(double chosen_measured, double best_measured) {
  if (!(best_measured > 0) || !std::isfinite(chosen_measured)) return std::nan("");
  return chosen_measured / best_measured - 1;
}

// ---- mapping space ---------------------------------------------------------------------------

std::vector<std::vector<std::string>> candidate_units(const Graph& g, const Platform& p, const UnitFilter& allowed) {
  std::vector<std::vector<std::string>> cand;
  const UnitSpec* cpu = p.first_of_kind("cpu");
  for (const auto& b : g.blocks) {
    std::vector<std::string> c;
    if (b.io && cpu && b.has_kind("cpu")) {
      c.push_back(cpu->id);
    } else {
      for (const auto& u : p.units)
        if (b.has_kind(u.kind) && (!allowed || allowed(b.id, u.id))) c.push_back(u.id);
    }
    if (c.empty()) throw InputError("graph: block " + b.id, "no unit of the platform it can run on (with a fitted time)", "at least one");
    cand.push_back(std::move(c));
  }
  return cand;
}

std::uint64_t count_mappings(const std::vector<std::vector<std::string>>& cand) {
  std::uint64_t n = 1;
  for (const auto& c : cand) {
    if (c.empty()) return 0;
    if (n > std::numeric_limits<std::uint64_t>::max() / c.size()) return std::numeric_limits<std::uint64_t>::max();
    n *= c.size();
  }
  return n;
}

Mapping mapping_at(const Graph& g, const std::vector<std::vector<std::string>>& cand, std::uint64_t i) {
  Mapping m;
  for (std::size_t b = 0; b < g.blocks.size(); ++b) {
    const auto& c = cand[b];
    m.assignment[g.blocks[b].id] = c[std::size_t(i % c.size())];
    i /= c.size();
  }
  return m;
}

std::vector<std::uint64_t> sample_indices(std::uint64_t total, std::uint64_t k, std::uint64_t seed) {
  std::vector<std::uint64_t> r;
  if (k == 0 || total == 0) return r;
  if (total <= k) {
    for (std::uint64_t i = 0; i < total; ++i) r.push_back(i);
    return r;
  }
  std::mt19937_64 rng(seed);
  // Stratum s is [floor(s·total/k), floor((s+1)·total/k)): non-empty since total > k.
  for (std::uint64_t s = 0; s < k; ++s) {
    auto lo = std::uint64_t((long double)(s) * (long double)(total) / (long double)(k));
    auto hi = std::uint64_t((long double)(s + 1) * (long double)(total) / (long double)(k));
    if (hi <= lo) hi = lo + 1;
    r.push_back(lo + std::uniform_int_distribution<std::uint64_t>(0, hi - lo - 1)(rng));
  }
  std::sort(r.begin(), r.end());
  r.erase(std::unique(r.begin(), r.end()), r.end());
  return r;
}

// ---- the command -----------------------------------------------------------------------------

namespace {

void say(const std::string& s) { std::fprintf(stderr, "[validate] %s\n", s.c_str()); }

std::string key_of(const Mapping& m) { return json(m.assignment).dump(); }

std::string mapping_id(std::size_t i) { return fmt::format("m-{:03d}", i); }

std::string fmt_num(double v, int digits = 3) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "n/a"; }

// One mapping of the validation: which roles it plays, its prediction, where it ran.
struct Entry {
  std::string id;
  Mapping mapping;
  std::vector<std::string> roles;  // all-cpu, all-pool, all-accel, partitioner, paper, sampled
  std::string status = "planned";  // planned | complete | failed | not available | interrupted
  std::string reason;
  double predicted_ms = std::nan("");
  double predicted_median_ms = std::nan("");  // the model on the per-block medians (robust to preemption)
  std::string predict_error;
  json blocks = json::object();  // block -> {unit, predicted_ms}
};

json entry_json(const Entry& e) {
  json j = {{"id", e.id}, {"roles", e.roles}, {"status", e.status}, {"folder", "mappings/" + e.id},
            {"assignment", e.mapping.assignment}, {"blocks", e.blocks}};
  if (!e.reason.empty()) j["reason"] = e.reason;
  j["predicted_ms"] = std::isfinite(e.predicted_ms) ? json(e.predicted_ms) : json(nullptr);
  j["predicted_median_ms"] = std::isfinite(e.predicted_median_ms) ? json(e.predicted_median_ms) : json(nullptr);
  if (!e.predict_error.empty()) j["predict_error"] = e.predict_error;
  if (!e.mapping.split.empty()) j["split"] = e.mapping.split;
  return j;
}

bool has_role(const json& roles, const std::string& r) {
  for (const auto& x : roles)
    if (x.get<std::string>() == r) return true;
  return false;
}

// Mean frame time per run: Σ of blocks and transfers per frame (sync), or each frame's span from
// its first start to its last end (async, where frames overlap and the span is the latency).
std::vector<double> per_run_frame_ms(const RunFolder& f, const std::string& model) {
  if (model != "async") return frame_time_cell(f).per_run;
  std::map<int, std::map<std::int64_t, std::pair<std::int64_t, std::int64_t>>> span;
  for (const auto& r : f.rows) {
    auto [it, fresh] = span[r.run].try_emplace(r.frame, r.start_ns, r.end_ns);
    if (!fresh) it->second = {std::min(it->second.first, r.start_ns), std::max(it->second.second, r.end_ns)};
  }
  std::vector<double> out;
  for (const auto& [run, frames] : span) {
    double s = 0;
    for (const auto& [fr, se] : frames) s += double(se.second - se.first) * 1e-6;
    out.push_back(frames.empty() ? 0 : s / double(frames.size()));
  }
  return out;
}

}  // namespace

ValidateResult validate(const ValidateOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  if (o.max_mappings < 1) throw InputError("--max-mappings", std::to_string(o.max_mappings), "at least 1");
  o.exec.validate();
  const fs::path out = fs::absolute(o.out).lexically_normal();
  ensure_writable_dir(out / "mappings");
  const Platform& platform = o.platform;
  std::unique_ptr<Algorithm> algo0 = o.make();
  const Graph g = algo0->graph();
  const std::string model = o.exec.model;

  json plan = {{"format", "adequa.validate-plan/1"}, {"algorithm", o.algorithm}, {"command", o.command_line},
               {"platform_source", o.platform_source}, {"inputs", o.inputs}, {"model", model}, {"seed", o.seed},
               {"max_mappings", o.max_mappings}, {"machine", machine_context()},
               {"protocol", {{"runs", o.exec.runs}, {"frames", o.exec.frames}, {"warmup", o.exec.warmup}}}};
  std::vector<Entry> entries;
  std::map<std::string, std::size_t> by_key;
  auto add = [&](const Mapping& m, const std::string& role) {
    auto k = key_of(m);
    if (auto it = by_key.find(k); it != by_key.end()) {
      auto& r = entries[it->second].roles;
      if (std::find(r.begin(), r.end(), role) == r.end()) r.push_back(role);
      return it->second;
    }
    Entry e;
    e.id = mapping_id(entries.size());
    e.mapping = m;
    e.roles = {role};
    by_key[k] = entries.size();
    entries.push_back(std::move(e));
    return entries.size() - 1;
  };

  // Runs entry e into mappings/<id>; a kept complete folder of the same mapping and protocol is reused.
  std::vector<double> mapping_seconds;
  auto run_entry = [&](Entry& e, std::size_t k, std::size_t n) {
    const fs::path dir = out / "mappings" / e.id;
    if (o.resume && fs::exists(dir / "summary.json")) {
      try {
        RunFolder rf = read_run_folder(dir, e.id, out);
        if (rf.status == "complete" && rf.runs_requested == o.exec.runs && rf.frames == o.exec.frames &&
            rf.summary.value("warmup", std::int64_t(-1)) == o.exec.warmup &&
            rf.summary.value("assignment", json()) == json(e.mapping.assignment)) {
          e.status = "complete";
          say(fmt::format("mapping {}/{} ({}): kept (complete, same mapping and protocol)", k, n, e.id));
          return;
        }
      } catch (const std::exception&) {
      }
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
    ensure_writable_dir(dir);
    write_file_atomic(dir / "mapping.json", dump_pretty(e.mapping.to_json()));
    std::string left = "";
    if (!mapping_seconds.empty()) {
      double mean = std::accumulate(mapping_seconds.begin(), mapping_seconds.end(), 0.0) / double(mapping_seconds.size());
      left = fmt::format(", about {:.0f} s left", mean * double(n - k + 1));
    }
    std::string roles = fmt::format("{}", fmt::join(e.roles, ", "));
    say(fmt::format("mapping {}/{} ({}, {}): {} runs x {} frames{}", k, n, e.id, roles, o.exec.runs, o.exec.frames, left));
    auto t0 = std::chrono::steady_clock::now();
    try {
      std::unique_ptr<Algorithm> algo = o.make();
      e.mapping.validate(algo->graph(), platform, e.id);
      SessionOptions so;
      so.exec = o.exec;
      so.exec.label = fmt::format("validate {}/{} {}", k, n, e.id);
      so.exec.progress = o.progress;
      so.out = dir;
      so.name = o.algorithm;
      so.mode = (dir / "mapping.json").string();
      so.trace = false;
      so.force = true;  // validate made this folder a moment ago and put only mapping.json in it
      so.inputs = o.inputs;
      so.inputs["mapping"] = "mapping.json";
      so.inputs["roles"] = e.roles;
      run_session(*algo, platform, e.mapping, so);
      e.status = "complete";
    } catch (const Interrupted&) {
      e.status = "interrupted";
      e.reason = "interrupted (SIGINT/SIGTERM); its complete runs are not used";
      write_run_status(dir, "failed", e.reason);
      throw;
    } catch (const std::exception& ex) {
      e.status = "failed";
      e.reason = ex.what();
      write_run_status(dir, "failed", e.reason);
      say(fmt::format("mapping {} failed: {}", e.id, e.reason));
    }
    mapping_seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };

  // 1. The single-kind mappings, always m-000 (all-cpu), m-001 (all-pool), m-002 (all-accel).
  const UnitSpec* pool = platform.first_of_kind("cpu_pool");
  const UnitSpec* acc = platform.first_of_kind("opencl");
  const UnitSpec* cpu = platform.first_of_kind("cpu");
  if (!cpu) throw InputError("platform", "no unit of kind cpu", "a cpu unit (the all-cpu mapping)");
  std::vector<std::pair<std::string, std::optional<Mapping>>> singles;
  std::map<std::string, std::string> skipped;
  singles.emplace_back("all-cpu", mode_mapping("cpu", g, platform));
  if (pool) singles.emplace_back("all-pool", mode_mapping("multicore", g, platform));
  else skipped["all-pool"] = "the platform has no cpu_pool unit";
  if (acc) {
    Mapping m = mode_mapping("cpu", g, platform);
    int n_acc = 0;
    for (const auto& b : g.blocks)
      if (!b.io && b.has_kind("opencl")) m.assignment[b.id] = acc->id, ++n_acc;
    if (n_acc) singles.emplace_back("all-accel", m);
    else skipped["all-accel"] = "no block of the graph implements opencl";
  } else {
    skipped["all-accel"] = "the platform has no accelerator (opencl) unit";
  }
  std::vector<std::size_t> single_idx;
  for (auto& [role, m] : singles) single_idx.push_back(add(*m, role));
  plan["skipped_single_kind"] = skipped;

  bool interrupted = false;
  auto finish = [&](const std::string& stage) {
    plan["mappings"] = json::array();
    for (const auto& e : entries) plan["mappings"].push_back(entry_json(e));
    plan["interrupted"] = interrupted;
    plan["stage"] = stage;
    plan["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    write_file_atomic(out / "validate-plan.json", dump_pretty(plan));
    ValidateResult r = write_validate_report(out, plan);
    r.interrupted = interrupted;
    if (interrupted) throw Interrupted();
    return r;
  };

  const bool fit_on_runs = o.profile_from.empty();
  try {
    if (fit_on_runs) {
      say(fmt::format("fitting on the single-kind mappings ({} of them)", single_idx.size()));
      for (std::size_t k = 0; k < single_idx.size(); ++k) {
        check_interrupt();
        run_entry(entries[single_idx[k]], k + 1, single_idx.size());
      }
    }
  } catch (const Interrupted&) {
    interrupted = true;
    say("interrupted while fitting: nothing to predict; the report lists what ran");
    return finish("fit");
  }

  // 2. The fitted profile and the model.
  Profile profile;
  json fit;
  if (fit_on_runs) {
    std::vector<std::string> used;
    for (std::size_t i : single_idx)
      if (entries[i].status == "complete") used.push_back(entries[i].id);
    MeasuredProfile mp = measured_profile(out / "mappings", used, out, false, nullptr);
    if (mp.used.empty()) {
      plan["fit"] = {{"source", "single-kind runs"}, {"used", json::array()}, {"error", "no single-kind mapping completed"}};
      finish("fit");
      throw ResultFailure("adequa validate: no single-kind mapping completed, so there is nothing to fit the model on (see validate.md)");
    }
    profile = mp.profile;
    json fed = json::array();
    for (std::size_t i : single_idx)
      if (entries[i].status == "complete") fed.push_back({{"id", entries[i].id}, {"roles", entries[i].roles}});
    fit = {{"source", "single-kind runs: mean time per invocation per block and unit kind (first mapping measuring a kind wins)"},
           {"used", mp.used}, {"fed", fed}};
  } else {
    profile = Profile::load(o.profile_from.string());
    fit = {{"source", "profile file " + o.profile_from.string() + " (e.g. the callgrind estimate)"}, {"used", json::array()},
           {"fed", json::array()}};
  }
  fs::path prof_file = out / "fitted.profile.json";
  profile.save(prof_file.string());
  fit["profile"] = "fitted.profile.json";
  plan["fit"] = fit;

  partition::BuildOptions bo;
  bo.split = false;  // the executor runs every block wholly on one unit (split mappings are refused)
  bo.profile_where = prof_file.string();
  partition::Problem prob = partition::build_problem(g, profile, platform, bo);
  // The same model on the fitted medians per invocation: on a loaded machine a preempted block
  // makes the mean, not the median (compared with the measured Σ of per-block medians).
  Profile robust = profile;
  for (auto& [id, b] : robust.blocks)
    for (auto& [kind, t] : b.time_ms)
      if (t.detail.contains("median")) t.mean = t.detail["median"].get<double>();
  partition::Problem prob_median = partition::build_problem(g, robust, platform, bo);
  partition::Options po;
  po.model = partition::parse_model(model);
  po.objective = partition::Objective::Latency;
  auto allowed = [&](const std::string& b, const std::string& u) {
    int bi = prob.block_index(b), ui = prob.unit_index(u);
    return bi >= 0 && ui >= 0 && prob.allowed(bi, ui);
  };
  auto cand = candidate_units(g, platform, allowed);
  const std::uint64_t total = count_mappings(cand);
  plan["space"] = {{"feasible_mappings", total}, {"units_per_block", json::object()}};
  for (std::size_t b = 0; b < g.blocks.size(); ++b) plan["space"]["units_per_block"][g.blocks[b].id] = cand[b];

  // 3. The partitioner's choice and the paper's mapping, then the sample.
  try {
    po.solver = partition::auto_solver(prob, po);
    partition::Summary s = partition::solve(prob, po);
    add(partition::to_mapping(prob, s), "partitioner");
    plan["partitioner"] = {{"solver", po.solver}, {"brief", s.BriefReport()}, {"predicted_ms", s.eval.latency_ms}, {"optimal", s.optimal}};
  } catch (const std::exception& e) {
    plan["partitioner"] = {{"error", e.what()}};
    say(std::string("partitioner failed: ") + e.what());
  }
  try {
    if (auto pm = algo0->accel_mapping(platform)) {
      pm->validate(g, platform, "the paper's mapping");
      add(*pm, "paper");
      plan["paper"] = {{"source", "Algorithm::accel_mapping (profiles/paper/<algorithm>-paper.mapping.json where the algorithm has one)"}};
    } else {
      plan["paper"] = {{"error", "the algorithm offers no paper mapping on this platform"}};
    }
  } catch (const std::exception& e) {
    plan["paper"] = {{"error", e.what()}};
  }
  const std::size_t fixed = entries.size();
  std::uint64_t want = std::uint64_t(o.max_mappings) > fixed ? std::uint64_t(o.max_mappings) - fixed : 0;
  bool all = total <= std::uint64_t(o.max_mappings);
  std::vector<std::uint64_t> idx = all ? sample_indices(total, total, o.seed) : sample_indices(total, want, o.seed);
  for (auto i : idx) add(mapping_at(g, cand, i), "sampled");
  // Sampled mappings that coincide with a fixed one do not count against the limit: top up.
  for (std::uint64_t extra = 1; !all && entries.size() < std::size_t(o.max_mappings) && extra < 8; ++extra)
    for (auto i : sample_indices(total, want, o.seed + extra)) {
      if (entries.size() >= std::size_t(o.max_mappings)) break;
      add(mapping_at(g, cand, i), "sampled");
    }
  plan["sampling"] = all ? json(fmt::format("all {} feasible mappings", total))
                         : json(fmt::format("{} of {} feasible mappings: the {} fixed ones (single-kind, partitioner, paper) and an even "
                                            "seeded sample (one in each of equal strata of the mixed-radix index; seed {})",
                                            entries.size(), total, fixed, o.seed));

  // 4. Predictions on the fitted model.
  for (auto& e : entries) {
    try {
      partition::Summary s;
      s.solver = "given";
      s.assignment = partition::assignment_from(prob, e.mapping, e.id);
      partition::finish_summary(prob, po, s);
      e.predicted_ms = s.eval.latency_ms;
      partition::Summary sm;
      sm.solver = "given";
      sm.assignment = partition::assignment_from(prob_median, e.mapping, e.id);
      partition::finish_summary(prob_median, po, sm);
      e.predicted_median_ms = sm.eval.latency_ms;
      for (const auto& t : s.schedule.tasks)
        e.blocks[prob.blocks[std::size_t(t.block)]] = {{"unit", prob.units[std::size_t(t.unit)].id}, {"predicted_ms", t.end - t.start}};
    } catch (const std::exception& ex) {
      e.predict_error = ex.what();
    }
  }

  // 5. Measure the others.
  try {
    std::size_t n = 0, k = 0;
    for (const auto& e : entries) n += e.status == "planned";
    for (auto& e : entries) {
      if (e.status != "planned") continue;
      check_interrupt();
      run_entry(e, ++k, n);
    }
  } catch (const Interrupted&) {
    interrupted = true;
    say("interrupted: the completed mappings are kept and reported (continue with the same command and --resume)");
  }
  return finish("measured");
}

// ---- the report ------------------------------------------------------------------------------

namespace {

struct Row {
  json plan;
  std::string id, folder;
  bool in_sample = false;
  bool measured = false, ok = false;
  std::string why;
  double predicted = std::nan("");
  double predicted_median = std::nan(""), measured_median = std::nan(""), error_median_pct = std::nan("");
  MeanCi ci;
  std::vector<double> per_run;
  double error_pct = std::nan("");
  std::vector<int> runs;
};

struct Metrics {
  int n = 0;
  double mape = std::nan(""), spearman = std::nan(""), kendall = std::nan("");
  json to_json() const {
    auto f = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    return {{"n", n}, {"mape_pct", f(mape)}, {"spearman", f(spearman)}, {"kendall_tau_b", f(kendall)}};
  }
};

// Σ over blocks and transfers of (median time per invocation × invocations per frame), over the
// complete runs: what the model computes, from times a preemption does not move.
double median_sum(const RunFolder& f) {
  std::map<std::string, std::vector<double>> ms;
  std::set<std::pair<int, std::int64_t>> frames;
  for (const auto& r : f.rows) {
    frames.insert({r.run, r.frame});
    ms[r.block].push_back(r.ms());
  }
  if (frames.empty()) return std::nan("");
  double s = 0;
  for (auto& [b, xs] : ms) s += compute_stats(xs).median * double(xs.size()) / double(frames.size());
  return s;
}

Metrics metrics_of(const std::vector<const Row*>& rows, bool median = false) {
  Metrics m;
  std::vector<double> p, x;
  for (const Row* r : rows) {
    if (median && !std::isfinite(r->error_median_pct)) continue;
    p.push_back(median ? r->predicted_median : r->predicted);
    x.push_back(median ? r->measured_median : r->ci.mean);
  }
  m.n = int(p.size());
  m.mape = mape_pct(p, x);
  m.spearman = spearman_rho(p, x);
  m.kendall = kendall_tau_b(p, x);
  return m;
}

std::string roles_str(const json& roles) {
  std::vector<std::string> r;
  for (const auto& x : roles) r.push_back(x.get<std::string>());
  return fmt::format("{}", fmt::join(r, ", "));
}

std::string assignment_str(const json& a) {
  std::vector<std::string> r;
  for (auto it = a.begin(); it != a.end(); ++it) r.push_back(it.key() + "=" + it.value().get<std::string>());
  return fmt::format("{}", fmt::join(r, " "));
}

}  // namespace

ValidateResult write_validate_report(const fs::path& out, const json& plan) {
  const std::string model = plan.value("model", "sync");
  std::set<std::string> fed;
  for (const auto& f : plan.value("fit", json::object()).value("fed", json::array())) fed.insert(f.value("id", ""));
  std::vector<Row> rows;
  for (const auto& pj : plan.value("mappings", json::array())) {
    Row r;
    r.plan = pj;
    r.id = pj.value("id", "");
    r.folder = pj.value("folder", "mappings/" + r.id);
    r.in_sample = fed.count(r.id) > 0;
    if (!pj["predicted_ms"].is_null()) r.predicted = pj["predicted_ms"].get<double>();
    if (pj.contains("predicted_median_ms") && !pj["predicted_median_ms"].is_null())
      r.predicted_median = pj["predicted_median_ms"].get<double>();
    const fs::path dir = out / r.folder;
    if (pj.value("status", "") == "planned" && !fs::exists(dir / "summary.json")) {
      r.why = plan.value("interrupted", false) ? "not run: the validation was interrupted before it" : "not run";
      rows.push_back(std::move(r));
      continue;
    }
    try {
      RunFolder f = read_run_folder(dir, r.id, out);
      if (f.usable() && f.status == "complete") {
        r.per_run = per_run_frame_ms(f, model);
        r.ci = mean_ci(r.per_run);
        r.runs = f.complete_runs;
        r.measured = true;
        r.measured_median = median_sum(f);
      } else {
        r.why = f.status + (f.reason.empty() ? "" : ": " + f.reason);
      }
    } catch (const std::exception& e) {
      r.why = e.what();
    }
    if (r.why.empty() && !r.measured) r.why = pj.value("reason", pj.value("status", "not measured"));
    if (r.measured && !std::isfinite(r.predicted))
      r.why = "no prediction: " + pj.value("predict_error", std::string("the model could not be fitted"));
    r.ok = r.measured && std::isfinite(r.predicted) && r.ci.mean > 0;
    if (r.ok) r.error_pct = (r.predicted - r.ci.mean) / r.ci.mean * 100;
    if (r.ok && r.measured_median > 0 && std::isfinite(r.predicted_median))
      r.error_median_pct = (r.predicted_median - r.measured_median) / r.measured_median * 100;
    rows.push_back(std::move(r));
  }
  std::vector<const Row*> ok_all, ok_oos;
  for (const auto& r : rows)
    if (r.ok) {
      ok_all.push_back(&r);
      if (!r.in_sample) ok_oos.push_back(&r);
    }
  Metrics m_all = metrics_of(ok_all), m_oos = metrics_of(ok_oos);
  Metrics r_all = metrics_of(ok_all, true), r_oos = metrics_of(ok_oos, true);
  const Row* best = nullptr;
  const Row* chosen = nullptr;
  const Row* paper = nullptr;
  for (const auto& r : rows) {
    if (r.measured && (!best || r.ci.mean < best->ci.mean)) best = &r;
    if (has_role(r.plan["roles"], "partitioner")) chosen = &r;
    if (has_role(r.plan["roles"], "paper")) paper = &r;
  }
  double reg = chosen && chosen->measured && best ? regret(chosen->ci.mean, best->ci.mean) : std::nan("");
  std::string within = "n/a";
  json within_j = nullptr;
  if (chosen && chosen->measured && best) {
    if (chosen == best) within = "yes (the partitioner's choice is the measured best)", within_j = true;
    else if (!std::isfinite(best->ci.half_width)) within = "no CI (fewer than 2 runs)";
    else {
      bool in = chosen->ci.mean <= best->ci.hi();
      within = fmt::format("{} (choice {} ms; best {} ms, 95 % CI [{}, {}])", in ? "yes" : "no", fmt_num(chosen->ci.mean),
                           fmt_num(best->ci.mean), fmt_num(best->ci.lo()), fmt_num(best->ci.hi()));
      within_j = in;
    }
  }

  // Per-block errors over the out-of-sample mappings: predicted per invocation against measured.
  struct BlockErr {
    double sum = 0;
    int n = 0;
    double worst = 0;
    std::string worst_id;
  };
  std::map<std::string, BlockErr> berr;  // "block on kind"
  for (const Row* r : ok_oos) {
    RunFolder f = read_run_folder(out / r->folder, r->id, out);
    std::map<std::string, std::string> kind_of;
    for (auto it = f.summary["units"].begin(); it != f.summary["units"].end(); ++it) kind_of[it.key()] = it.value().value("kind", "");
    for (auto it = r->plan["blocks"].begin(); it != r->plan["blocks"].end(); ++it) {
      Cell c = block_invocation_cell(f, it.key());
      if (!c.available || !(c.mean > 0)) continue;
      double e = std::abs(it.value()["predicted_ms"].get<double>() - c.mean) / c.mean * 100;
      std::string unit = it.value()["unit"].get<std::string>();
      BlockErr& b = berr[it.key() + " on " + (kind_of.count(unit) ? kind_of[unit] : unit)];
      b.sum += e;
      ++b.n;
      if (e >= b.worst) b.worst = e, b.worst_id = r->id;
    }
  }
  std::vector<std::pair<std::string, BlockErr>> blist(berr.begin(), berr.end());
  std::sort(blist.begin(), blist.end(), [](const auto& a, const auto& b) { return a.second.sum / a.second.n > b.second.sum / b.second.n; });
  std::vector<const Row*> worst(ok_all.begin(), ok_all.end());
  std::sort(worst.begin(), worst.end(), [](const Row* a, const Row* b) { return std::abs(a->error_pct) > std::abs(b->error_pct); });

  // ---- validate.csv / validate.json ----
  std::string csv = "id,roles,in_sample,status,predicted_ms,measured_ms,ci95_ms,n_runs,error_pct,per_run_ms,folder,assignment\n";
  json jm = json::array();
  for (const auto& r : rows) {
    csv += fmt::format("{},\"{}\",{},\"{}\",{},{},{},{},{},\"{}\",{},\"{}\"\n", r.id, roles_str(r.plan["roles"]), r.in_sample ? 1 : 0,
                       r.ok ? "ok" : r.why, std::isfinite(r.predicted) ? fmt::format("{:.6f}", r.predicted) : "",
                       r.measured ? fmt::format("{:.6f}", r.ci.mean) : "",
                       r.measured && std::isfinite(r.ci.half_width) ? fmt::format("{:.6f}", r.ci.half_width) : "", r.per_run.size(),
                       std::isfinite(r.error_pct) ? fmt::format("{:.3f}", r.error_pct) : "", fmt::join(r.per_run, " "), r.folder,
                       assignment_str(r.plan["assignment"]));
    auto f = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    json e = {{"id", r.id}, {"roles", r.plan["roles"]}, {"in_sample", r.in_sample}, {"ok", r.ok}, {"predicted_ms", f(r.predicted)},
              {"folder", r.folder}, {"source", r.folder + "/records.csv"}, {"assignment", r.plan["assignment"]}};
    if (r.measured)
      e["measured"] = {{"mean_ms", r.ci.mean}, {"ci95_ms", f(r.ci.half_width)}, {"n_runs", r.per_run.size()}, {"per_run_ms", r.per_run},
                       {"runs", r.runs}};
    if (!r.ok) e["why"] = r.why;
    e["error_pct"] = f(r.error_pct);
    e["predicted_median_ms"] = f(r.predicted_median);
    e["measured_median_ms"] = f(r.measured_median);
    e["error_median_pct"] = f(r.error_median_pct);
    jm.push_back(e);
  }
  write_file_atomic(out / "validate.csv", csv);
  auto f = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json summary = {{"format", "adequa.validate/1"}, {"algorithm", plan.value("algorithm", "")}, {"command", plan.value("command", "")},
                  {"model", model}, {"protocol", plan.value("protocol", json::object())}, {"fit", plan.value("fit", json::object())},
                  {"space", plan.value("space", json::object())}, {"sampling", plan.value("sampling", json(""))},
                  {"partitioner", plan.value("partitioner", json::object())}, {"paper", plan.value("paper", json::object())},
                  {"skipped_single_kind", plan.value("skipped_single_kind", json::object())},
                  {"metrics", {{"all", m_all.to_json()}, {"out_of_sample", m_oos.to_json()}}},
                  {"metrics_median", {{"all", r_all.to_json()}, {"out_of_sample", r_oos.to_json()},
                                      {"definition", "predicted on the fitted medians per invocation against the measured "
                                                     "Σ of per-block medians × invocations per frame (robust to preemption)"}}},
                  {"regret", f(reg)}, {"predicted_optimum_within_best_ci", within_j},
                  {"best", best ? json(best->id) : json(nullptr)}, {"chosen", chosen ? json(chosen->id) : json(nullptr)},
                  {"interrupted", plan.value("interrupted", false)}, {"mappings", jm}};
  json wb = json::array();
  for (std::size_t i = 0; i < std::min<std::size_t>(5, blist.size()); ++i)
    wb.push_back({{"block", blist[i].first}, {"mean_abs_error_pct", blist[i].second.sum / blist[i].second.n}, {"n", blist[i].second.n},
                  {"worst_mapping", blist[i].second.worst_id}, {"worst_error_pct", blist[i].second.worst}});
  summary["largest_block_errors"] = wb;
  json wm = json::array();
  for (std::size_t i = 0; i < std::min<std::size_t>(5, worst.size()); ++i)
    wm.push_back({{"id", worst[i]->id}, {"error_pct", worst[i]->error_pct}});
  summary["largest_mapping_errors"] = wm;
  int failed = 0;
  for (const auto& r : rows) failed += r.plan.value("status", "") == "failed";
  summary["failed"] = failed;
  write_file_atomic(out / "validate.json", dump_pretty(summary));

  // ---- figures ----
  ensure_writable_dir(out / "figures");
  json scatter = {{"plot", "scatter"}, {"title", plan.value("algorithm", "") + ": predicted vs measured frame time (" + model + " model)"},
                  {"points", json::array()}};
  json sorted = {{"plot", "sorted"}, {"title", plan.value("algorithm", "") + ": measured frame time per mapping, sorted (95 % CI)"},
                 {"bars", json::array()}};
  std::vector<const Row*> by_time;
  for (const auto& r : rows)
    if (r.measured) by_time.push_back(&r);
  std::sort(by_time.begin(), by_time.end(), [](const Row* a, const Row* b) { return a->ci.mean < b->ci.mean; });
  for (const Row* r : ok_all)
    scatter["points"].push_back({{"id", r->id}, {"predicted", r->predicted}, {"measured", r->ci.mean}, {"ci", f(r->ci.half_width)},
                                 {"roles", r->plan["roles"]}, {"in_sample", r->in_sample}});
  for (const Row* r : by_time)
    sorted["bars"].push_back({{"id", r->id}, {"measured", r->ci.mean}, {"ci", f(r->ci.half_width)}, {"predicted", f(r->predicted)},
                              {"roles", r->plan["roles"]}});
  write_file_atomic(out / "figures" / "validate-scatter.json", dump_pretty(scatter));
  write_file_atomic(out / "figures" / "validate-sorted.json", dump_pretty(sorted));
  bool ok1 = !ok_all.empty() && run_plot("validate", scatter, out / "figures" / "validate-scatter.png");
  bool ok2 = !by_time.empty() && run_plot("validate", sorted, out / "figures" / "validate-sorted.png");

  // ---- validate.md ----
  std::string md = "# adequa validate: " + plan.value("algorithm", std::string("?")) + "\n\n";
  md += "Command: `" + plan.value("command", std::string("")) + "`. Platform: " + plan.value("platform_source", std::string("")) + ". ";
  const json& pr = plan["protocol"];
  md += fmt::format("Protocol per mapping: {} runs x {} frames (+{} warm-up), {} model.", pr.value("runs", 0), pr.value("frames", 0),
                    pr.value("warmup", 0), model);
  if (plan.value("interrupted", false)) md += " **Interrupted**: only the mappings that completed are reported.";
  md += "\n\n## What the model was fitted on\n\n";
  const json fit = plan.value("fit", json::object());
  md += fit.value("source", std::string("(not fitted)")) + ".";
  if (!fit.value("fed", json::array()).empty()) {
    md += " Fed by:";
    for (const auto& x : fit["fed"])
      md += " `" + x.value("id", "") + "` (" + roles_str(x["roles"]) + ", `mappings/" + x.value("id", "") + "`)";
    md += ".";
  }
  const json skipped = plan.value("skipped_single_kind", json::object());
  for (auto it = skipped.begin(); it != skipped.end(); ++it) md += " " + it.key() + " skipped: " + it.value().get<std::string>() + ".";
  if (fit.contains("error")) md += " " + fit["error"].get<std::string>() + ".";
  md += " Fitted profile: `fitted.profile.json`.\n\n";
  md += "The measured single-kind mappings are **in sample**: the model was fitted on their own runs, so their error measures "
        "repeatability, not prediction. Every metric is given over all mappings and over the out-of-sample ones only.\n\n";
  md += "## Mapping space\n\n";
  if (plan.contains("space")) md += fmt::format("{} feasible mappings. ", plan["space"].value("feasible_mappings", std::uint64_t(0)));
  md += plan.value("sampling", json("")).is_string() ? plan.value("sampling", std::string("")) : std::string("");
  md += ".\n\n";
  if (plan.contains("partitioner")) {
    const json& p = plan["partitioner"];
    md += p.contains("error")
              ? "The partitioner failed: " + p["error"].get<std::string>() + ".\n\n"
              : "The partitioner's choice (`" + p.value("solver", "") + "` on the fitted profile): " + p.value("brief", "") + "\n\n";
  }
  if (plan.contains("paper") && plan["paper"].contains("error"))
    md += "The paper's mapping: " + plan["paper"]["error"].get<std::string>() + ".\n\n";

  md += "## Summary\n\n| over | n | MAPE % | Spearman | Kendall tau-b |\n|---|---:|---:|---:|---:|\n";
  md += fmt::format("| all mappings | {} | {} | {} | {} |\n", m_all.n, fmt_num(m_all.mape, 2), fmt_num(m_all.spearman),
                    fmt_num(m_all.kendall));
  md += fmt::format("| out of sample | {} | {} | {} | {} |\n", m_oos.n, fmt_num(m_oos.mape, 2), fmt_num(m_oos.spearman),
                    fmt_num(m_oos.kendall));
  md += fmt::format("| all, medians | {} | {} | {} | {} |\n", r_all.n, fmt_num(r_all.mape, 2), fmt_num(r_all.spearman),
                    fmt_num(r_all.kendall));
  md += fmt::format("| out of sample, medians | {} | {} | {} | {} |\n\n", r_oos.n, fmt_num(r_oos.mape, 2), fmt_num(r_oos.spearman),
                    fmt_num(r_oos.kendall));
  md += "The first two rows are the claim: mean frame times. The \"medians\" rows compare the same model on the fitted medians per "
        "invocation with the measured Σ of per-block medians: where they are much better than the means, the misses come from "
        "preemption and load on this machine (a few long frames), not from the model's composition of block costs.\n\n";
  if (best) md += fmt::format("Measured best: `{}` ({} ms). ", best->id, fmt_num(best->ci.mean));
  if (chosen) md += fmt::format("The partitioner's choice: `{}` ({} ms measured, {} ms predicted). ", chosen->id,
                                chosen->measured ? fmt_num(chosen->ci.mean) : "not measured", fmt_num(chosen->predicted));
  md += fmt::format("Regret (its measured time / the measured best − 1): {}. ",
                    std::isfinite(reg) ? fmt::format("{:.2f} %", reg * 100) : "n/a");
  md += "Predicted optimum within the measured optimum's 95 % CI: " + within + ".";
  if (paper)
    md +=
        fmt::format(" The paper's mapping: `{}` ({} ms measured).", paper->id, paper->measured ? fmt_num(paper->ci.mean) : "not measured");
  md += "\n\n";
  if (!worst.empty()) {
    md += "Largest mapping errors:";
    for (std::size_t i = 0; i < std::min<std::size_t>(3, worst.size()); ++i)
      md += fmt::format(" `{}` ({} %{})", worst[i]->id, fmt_num(worst[i]->error_pct, 1), worst[i]->in_sample ? ", in sample" : "");
    md += ".\n\n";
  }
  if (!blist.empty()) {
    md += "Largest block errors (out of sample, |predicted − measured| per invocation, mean over mappings):";
    for (std::size_t i = 0; i < std::min<std::size_t>(3, blist.size()); ++i)
      md += fmt::format(" {} ({} %, worst in `{}`: {} %)", blist[i].first, fmt_num(blist[i].second.sum / blist[i].second.n, 1),
                        blist[i].second.worst_id, fmt_num(blist[i].second.worst, 1));
    md += ".\n\n";
  }
  md += ok1 ? "![predicted vs measured](figures/validate-scatter.png)\n\n"
            : "Scatter plot not drawn (no point, or python3/matplotlib missing): data in `figures/validate-scatter.json`.\n\n";
  md += ok2 ? "![sorted](figures/validate-sorted.png)\n\n" : "Sorted plot not drawn: data in `figures/validate-sorted.json`.\n\n";
  md += "## Per mapping\n\nPredicted: the " + model + " model on the fitted profile" +
        (model == "sync" ? " (expected latency: blocks weighted by activation plus modelled transfers)" : " (makespan)") +
        ". Measured: per run the mean frame time (" + (model == "sync" ? "Σ of block and transfer times per frame" : "each frame's span") +
        "), mean ± 95 % CI (Student's t) over the run means. Error = (predicted − measured) / measured.\n\n";
  md += "| mapping | roles | sample | predicted ms | measured ms ± CI (n) | error % | predicted / measured, medians ms | error % "
        "| folder |\n|---|---|---|---:|---:|---:|---:|---:|---|\n";
  for (const auto& r : rows) {
    std::string meas =
        r.measured ? fmt::format("{} ± {} ({})", fmt_num(r.ci.mean), fmt_num(r.ci.half_width), r.per_run.size()) : "— (" + r.why + ")";
    md += fmt::format("| `{}` | {} | {} | {} | {} | {} | {} / {} | {} | `{}` |\n", r.id, roles_str(r.plan["roles"]),
                      r.in_sample ? "in" : "out", fmt_num(r.predicted), meas, fmt_num(r.error_pct, 2), fmt_num(r.predicted_median),
                      fmt_num(r.measured_median), fmt_num(r.error_median_pct, 2), r.folder);
  }
  md += "\nAssignments: `validate.csv` (one row per mapping) and each folder's `mapping.json`. All figures: `validate.json`.\n";
  write_file_atomic(out / "validate.md", md);
  ValidateResult res;
  res.out = out;
  res.report = out / "validate.md";
  res.summary = summary;
  res.failed = failed;
  return res;
}

}  // namespace adequa::report
