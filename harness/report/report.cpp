// The report: tables, figures and report.md from the folders the pipeline wrote, and the
// `--paper` report from profiles/paper/. Reads files only; every figure comes from records.
#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/paper_mapping.hpp"
#include "harness/report/accuracy.hpp"
#include "harness/report/cpu_load.hpp"
#include "harness/report/internal.hpp"
#include "harness/report/reproduce_log.hpp"
#include "harness/report/reproduce.hpp"
#include "harness/report/tables.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"
#include "harness/util/stats.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::report {
namespace fs = std::filesystem;
namespace cg = adequa::callgrind;

// ---- measured profile ---------------------------------------------------------------------------

std::vector<int> fit_runs(const RunFolder& f) {
  const auto& r = f.complete_runs;
  if (r.size() <= 1) return r;
  return std::vector<int>(r.begin(), r.begin() + long((r.size() + 1) / 2));
}
std::vector<int> check_runs(const RunFolder& f) {
  const auto& r = f.complete_runs;
  if (r.size() <= 1) return r;
  return std::vector<int>(r.begin() + long((r.size() + 1) / 2), r.end());
}
RunFolder subset(const RunFolder& f, const std::vector<int>& runs) {
  RunFolder s = f;
  std::set<int> keep(runs.begin(), runs.end());
  s.rows.clear();
  for (const auto& r : f.rows)
    if (keep.count(r.run)) s.rows.push_back(r);
  s.complete_runs = runs;
  return s;
}

MeasuredProfile measured_profile(const fs::path& sdir, const std::vector<std::string>& modes, const fs::path& root, bool fit_only,
                                 const Study* study) {
  MeasuredProfile mp;
  mp.profile.meta = {{"source", "adequa reproduce: mean time per invocation from the records of the mapping runs"},
                     {"fit_runs_only", fit_only}};
  for (const std::string& mode : modes) {
    if (mode == "partitioned") continue;
    RunFolder f = study ? read_study_folder(sdir / mode, mode, root, *study) : read_run_folder(sdir / mode, mode, root);
    if (!f.usable()) continue;
    if (fit_only) f = subset(f, fit_runs(f));
    std::map<std::string, std::string> kind_of;
    for (auto it = f.summary["units"].begin(); it != f.summary["units"].end(); ++it) kind_of[it.key()] = it.value().value("kind", "");
    std::map<std::string, std::vector<double>> ms;
    std::map<int, std::set<std::int64_t>> frames;
    for (const auto& r : f.rows) {
      frames[r.run].insert(r.frame);
      if (!r.transfer()) ms[r.block].push_back(r.ms());
    }
    std::size_t nframes = 0;
    for (const auto& [run, fr] : frames) nframes += fr.size();
    std::map<std::string, std::string> groups;
    if (fs::exists(f.dir / "graph.json")) {
      Graph g = Graph::load((f.dir / "graph.json").string());
      for (const auto& b : g.blocks) {
        groups[b.id] = b.group;
        mp.profile.blocks[b.id].io = b.io;
      }
    }
    for (const auto& [block, xs] : ms) {
      std::string kind = kind_of[f.block_unit[block]];
      BlockProfile& bp = mp.profile.blocks[block];
      bp.group = groups[block];
      if (bp.time_ms.count(kind)) continue;
      SampleStats st = compute_stats(xs);
      TimeEstimate t;
      t.mean = st.mean;
      t.std = st.std;
      t.n = st.n;
      t.detail = {{"median", st.median}, {"p95", st.p95}, {"from", f.rel + "/records.csv"}, {"runs", f.complete_runs}};
      bp.time_ms[kind] = t;
      if (nframes) bp.activation = std::min(1.0, double(xs.size()) / double(nframes));
    }
    mp.used.push_back(fmt::format("{} runs {}", f.rel, fmt::join(f.complete_runs, " ")));
  }
  fs::path cgp = sdir / "profile" / "profile.json";
  if (fs::exists(cgp) && fs::exists(sdir / "profile" / "status.json") &&
      load_json_file(sdir / "profile" / "status.json").value("status", "") == "complete") {
    Profile c = Profile::load(cgp.string());
    for (auto& [id, b] : mp.profile.blocks)
      if (auto it = c.blocks.find(id); it != c.blocks.end()) b.events = it->second.events;
    mp.profile.events = c.events;
  }
  return mp;
}

namespace {

// The summary of a validate.json inside the report: the metrics out of sample and over all
// mappings, the partitioner's regret, each against issue 17's targets (computed here, not in prose).
std::string validate_markdown(const json& v, const std::string& folder) {
  auto num = [](const json& x, const char* f) { return x.is_number() ? fmt::format(fmt::runtime(f), x.get<double>()) : std::string("n/a"); };
  auto target = [](const json& x, bool at_least, double limit) -> std::string {
    if (!x.is_number()) return "not computed";
    double d = x.get<double>();
    return (at_least ? d >= limit : d <= limit) ? "met" : "**missed**";
  };
  const json& m = v.value("metrics", json::object());
  const json a = m.value("all", json::object()), o = m.value("out_of_sample", json::object());
  std::string md = fmt::format("Fitted on {}; {} ({} model). Predicted = the model's frame time for the mapping; measured = its runs "
                               "(`{}/validate.md` has every mapping with its run folder).\n\n",
                               v.value("fit", json::object()).value("source", std::string("the single-kind mappings' runs")),
                               v.value("sampling", json("")).is_string() ? v.value("sampling", std::string()) : std::string("mappings measured"),
                               v.value("model", std::string("sync")), folder);
  md += "| figure | out of sample | all mappings | target (out of sample) |\n|---|---:|---:|---|\n";
  md += fmt::format("| mappings | {} | {} | |\n", o.value("n", 0), a.value("n", 0));
  md += fmt::format("| MAPE | {} | {} | ≤ 10 %: {} |\n", num(o.value("mape_pct", json()), "{:.1f} %"), num(a.value("mape_pct", json()), "{:.1f} %"),
                    target(o.value("mape_pct", json()), false, 10));
  md += fmt::format("| Spearman ρ | {} | {} | ≥ 0.9: {} |\n", num(o.value("spearman", json()), "{:.3f}"), num(a.value("spearman", json()), "{:.3f}"),
                    target(o.value("spearman", json()), true, 0.9));
  md += fmt::format("| Kendall τ-b | {} | {} | |\n", num(o.value("kendall_tau_b", json()), "{:.3f}"), num(a.value("kendall_tau_b", json()), "{:.3f}"));
  const json reg = v.value("regret", json());
  md += fmt::format("| partitioner's regret (measured time of its choice / best measured − 1) | {} | | ≤ 5 %: {} |\n",
                    reg.is_number() ? fmt::format("{:.1f} %", reg.get<double>() * 100) : std::string("n/a"),
                    reg.is_number() ? (reg.get<double>() <= 0.05 ? std::string("met") : std::string("**missed**")) : std::string("not computed"));
  const json within = v.value("predicted_optimum_within_best_ci", json());
  md += fmt::format("| its choice within the measured best's 95 % CI | {} | | |\n",
                    within.is_boolean() ? (within.get<bool>() ? "yes" : "no") : std::string("n/a"));
  md += "\n";
  if (v.contains("chosen") && v.contains("best") && v["chosen"].is_string() && v["best"].is_string())
    md += "The partitioner chose `" + v["chosen"].get<std::string>() + "`; the measured best is `" + v["best"].get<std::string>() + "`.";
  const json worst = v.value("largest_mapping_errors", json::array());
  if (!worst.empty()) {
    std::vector<std::string> w;
    for (const auto& e : worst) w.push_back(fmt::format("`{}` {:+.1f} %", e.value("id", std::string("?")), e.value("error_pct", 0.0)));
    md += " Largest mapping errors: " + fmt::format("{}", fmt::join(w, ", ")) + ".";
  }
  const json wb = v.value("largest_block_errors", json::array());
  if (!wb.empty()) {
    std::vector<std::string> w;
    for (const auto& e : wb) w.push_back(fmt::format("{} {:.1f} % mean |error|", e.value("block", std::string("?")), e.value("mean_abs_error_pct", 0.0)));
    md += " Blocks the model misses most: " + fmt::format("{}", fmt::join(w, ", ")) + ".";
  }
  if (int f = v.value("failed", 0)) md += fmt::format(" **{} mappings failed** (listed in `{}/validate.md`).", f, folder);
  md += "\n\nFigures: `" + folder + "/figures/`.\n\n";
  return md;
}

// The machine lines of "How this was made": what decides whether two results compare (issue 17).
std::string machine_markdown(const json& m) {
  auto load = [](const json& a) {
    if (!a.is_array() || a.size() != 3) return std::string("unknown");
    return fmt::format("{:.2f} / {:.2f} / {:.2f}", a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  };
  std::string md = "- machine: " + m.value("cpu", std::string("?")) + ", " + std::to_string(m.value("cores", 0)) + " hardware threads, " +
                   m.value("system", std::string("")) + "; frequency governor: " + m.value("governor", std::string("not recorded")) + "\n";
  if (m.contains("load_average"))
    md += "- load average (1 / 5 / 15 min) at the start: " + load(m["load_average"]) +
          (m.contains("load_average_end") ? ", at the end: " + load(m["load_average_end"]) : std::string()) + "\n";
  if (m.contains("compiler"))
    md += "- build: " + m.value("compiler", std::string("?")) + ", " + m.value("build_type", std::string("?")) + ", commit " +
          (m.value("commit", std::string()).empty() ? std::string("unknown") : m.value("commit", std::string())) + "\n";
  return md;
}

std::string slug(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (std::isalnum((unsigned char)c)) o += char(std::tolower((unsigned char)c));
    else if (!o.empty() && o.back() != '-') o += '-';
  }
  while (!o.empty() && o.back() == '-') o.pop_back();
  return o;
}

std::string pct(double v) { return std::isnan(v) ? "n/a" : fmt::format("{:.2f}", v); }

struct TableFiles {
  std::string md, csv, tex, json;
};
TableFiles write_table_files(const BuiltTable& t, const fs::path& dir, const fs::path& root) {
  ensure_writable_dir(dir);
  std::string base = slug(t.spec.id);
  write_file_atomic(dir / (base + ".md"), "## " + t.spec.id + " — " + t.spec.title + "\n\n" + table_markdown(t));
  write_file_atomic(dir / (base + ".csv"), table_csv(t));
  write_file_atomic(dir / (base + ".tex"), table_latex(t));
  write_file_atomic(dir / (base + ".json"), dump_pretty(table_json(t)));
  auto rel = [&](const std::string& ext) { return fs::relative(dir / (base + ext), root).string(); };
  return {rel(".md"), rel(".csv"), rel(".tex"), rel(".json")};
}

std::optional<Profile> load_paper(const Plan& plan, const TableSpec& t) {
  if (t.paper_profile.empty()) return std::nullopt;
  fs::path p = plan.resolve(t.paper_profile);
  if (!fs::exists(p)) return std::nullopt;
  return Profile::load(p.string());
}

// Per frame count of the growth x-variable from the algorithm's output file (GrowthSpec).
std::map<std::int64_t, double> growth_x(const GrowthSpec& g, const fs::path& dir, std::string* why) {
  std::map<std::int64_t, double> at;
  fs::path f = dir / g.file;
  if (!fs::exists(f)) {
    *why = "no " + g.file + " in " + dir.string();
    return at;
  }
  json j = load_json_file(f);
  JsonView v(j, f.string());
  JsonView arr = v.at(g.array);
  arr.require_array();
  for (std::size_t i = 0; i < arr.size(); ++i) {
    std::int64_t fr = arr.at(i).at(g.frame_key).get_int();
    double c = g.count_key.empty() ? 1.0 : double(arr.at(i).at(g.count_key).get_int()) + 1.0;
    if (g.count_key.empty()) at[fr] += c;
    else at[fr] = std::max(at[fr], c);
  }
  // Running value: count (or 1 + largest id) among entries up to each frame.
  double run = 0;
  for (auto& [fr, c] : at) {
    run = g.count_key.empty() ? run + c : std::max(run, c);
    c = run;
  }
  return at;
}

double value_at(const std::map<std::int64_t, double>& m, std::int64_t frame) {
  auto it = m.upper_bound(frame);
  if (it == m.begin()) return 0;
  return std::prev(it)->second;
}

struct StudyFacts {
  std::string id, title;
  double frame_cpu = NAN, frame_multi = NAN, multi_acc = NAN;
  std::vector<double> runs_cpu, runs_multi;        // per-run means behind frame_cpu / frame_multi
  std::string multi_verdict;                      // Welch's t test, multicore against cpu
  double multi_p = NAN;
  std::vector<std::string> invalid;               // INVALID mappings (accuracy gates)
  std::map<std::string, double> frame_by_mapping;  // every usable mapping, same blocks as frame_cpu
  double first_q = NAN, last_q = NAN;  // mean ms per frame in the first and last quarter (cpu)
  std::string growth_label;
  double growth_slope = NAN;           // ms per 1000 x units (sum of blocks)
  std::string accel_status;
  std::vector<std::pair<std::string, double>> accel_rows;  // row, acc % vs multicore
  std::string biggest_group_ours, biggest_group_paper;
};

}  // namespace

ReproduceResult write_report(const Plan& plan, const Platform& platform, const fs::path& out, const json& context_in) {
  // Rewriting a report without new context (tests, tools) keeps the context of the run that made it.
  json context = context_in;
  if (context.empty() && fs::exists(out / "reproduce.json")) context = load_json_file(out / "reproduce.json").value("context", json::object());
  ReproduceResult res;
  res.out = out;
  json summary = {{"format", "adequa.reproduce/1"}, {"context", context}, {"platform", platform.name}, {"studies", json::object()}};
  const fs::path tables_dir = out / "tables", fig_dir = out / "figures";
  ensure_writable_dir(tables_dir);
  ensure_writable_dir(fig_dir);
  std::string md;
  md += "# Reproduction of the paper's study on " + platform.name + "\n\n";
  md += "Paper: \"Workload Partitioning of a Bio-inspired Simultaneous Localization and Mapping Algorithm on an Embedded "
        "Architecture\" (published values: `profiles/paper/`, `../shared/design/paper-tables.md`).\n\n";
  md += "## How this was made\n\n";
  // Every invocation into this folder (a full protocol is often interrupted and resumed); without
  // a log (folders made by hand or by an older version) only the last command is known.
  const json log = load_reproduce_log(out);
  const std::string log_md = log_markdown(log);
  if (log_md.empty()) md += "```sh\n" + context.value("command", std::string("adequa reproduce")) + "\n```\n\n";
  else md += log_md;
  const json& proto = context.value("protocol", json::object());
  md += fmt::format("- protocol: {} runs × {} frames (+{} warm-up frames per run), {} model{}; the paper: 20 runs over at least 1000 timestamps\n",
                    proto.value("runs", 0), proto.value("frames", 0), proto.value("warmup", 0), proto.value("model", std::string("sync")),
                    context.value("quick", false) ? " (`--quick`)" : "");
  md += "- platform: `" + context.value("platform_source", platform.name) + "`: ";
  for (const auto& u : platform.units) md += fmt::format("{} ({}, {} thread(s), memory {}) ", u.id, u.kind, u.threads, u.memory);
  md += "\n";
  if (context.contains("machine")) md += machine_markdown(context["machine"]);
  {
    // The OpenCL devices the runs used, as their summaries recorded them (platform, device, driver).
    std::set<std::string> devs;
    for (const Study& st : plan.studies)
      for (const auto& mode : st.modes) {
        std::error_code ec;
        const fs::path sf = out / st.id / mode / "summary.json";
        if (!fs::is_regular_file(sf, ec)) continue;
        json sj;
        try {
          sj = load_json_file(sf);
        } catch (const std::exception&) {
          continue;
        }
        const json units = sj.value("units", json::object());
        for (const auto& [id, u] : units.items()) {
          if (u.value("kind", "") != "opencl" || !u.contains("device")) continue;
          const json& d = u["device"];
          devs.insert(fmt::format("{} on {} ({}; driver {})", d.value("device_name", std::string("?")), d.value("platform_name", std::string("?")),
                                  d.value("version", std::string("?")), d.value("driver_version", std::string("not recorded"))));
        }
      }
    for (const auto& d : devs) md += "- OpenCL device: " + d + "\n";
  }
  md += "- plan: `" + context.value("plan", std::string("")) + "` (studies, table layouts, paper values)\n";
  if (context.contains("wall_s")) md += fmt::format("- wall time of the last command: {:.1f} s\n", context["wall_s"].get<double>());
  if (context.value("interrupted", false))
    md += "- **interrupted**: the tables below hold only what completed; `--resume` continues the missing and partial runs\n";
  if (log_md.empty() && context.contains("steps") && !context["steps"].empty()) {
    md += "\n| step | status | wall s |\n|---|---|---:|\n";
    for (const auto& s : context["steps"]) md += fmt::format("| {} | {} | {:.1f} |\n", s["step"].get<std::string>(), s["status"].get<std::string>(), s["wall_s"].get<double>());
  }
  md += "\n";

  // The headline: each study's frame time per mapping, from the records (the README's table is
  // this file, checked by a test; issue 17, item 7).
  md += "@@HEADLINE@@";
  json headline = json::object();
  std::string headline_md;
  std::vector<StudyFacts> facts;
  for (const Study& st : plan.studies) {
    const fs::path sdir = out / st.id;
    if (!fs::exists(sdir)) continue;
    StudyFacts sf;
    sf.id = st.id;
    sf.title = st.title;
    json sj = {{"algorithm", st.algorithm}, {"preset", st.preset}, {"mappings", json::object()}, {"tables", json::object()}};
    md += "# " + st.title + "\n\n";
    std::map<std::string, RunFolder> folders;
    md += "## Runs\n\n| mapping | status | complete runs | frames per run | accuracy (last run) | folder | note |\n|---|---|---:|---:|---|---|---|\n";
    std::map<std::string, AccuracyCheck> checks;
    for (const std::string& mode : st.modes) {
      AccuracyCheck acc;
      RunFolder f = read_study_folder(sdir / mode, mode, out, st, &acc);
      if (acc.checked) checks[mode] = acc;
      if (acc.checked && !acc.valid) res.invalid.push_back(st.id + "/" + mode + ": " + f.reason);
      if (f.status == "failed") res.failed.push_back(st.id + "/" + mode + ": " + f.reason);
      md += fmt::format("| {} | {} | {}/{} | {} | {} | `{}` | {} |\n", mode, f.status == "INVALID" ? "**INVALID**" : f.status, f.complete_runs.size(),
                        f.runs_requested, f.frames, acc.checked ? acc.text() : (st.accuracy.empty() ? "no gates in the plan" : "—"), f.rel,
                        f.status == "INVALID" ? "not in any table, figure, model or conclusion" : f.reason);
      for (const auto& r : f.runs)
        if (r.status != "complete")
          md += fmt::format("| | run {} {} | | {}/{} frames | `{}/records.partial.csv` | not averaged |\n", r.run, r.status, r.frames_done,
                            r.frames_planned, f.rel);
      json runs = json::array();
      for (const auto& r : f.runs) runs.push_back({{"run", r.run}, {"status", r.status}, {"frames_done", r.frames_done}});
      sj["mappings"][mode] = {{"status", f.status}, {"reason", f.reason}, {"complete_runs", f.complete_runs}, {"runs", runs}, {"folder", f.rel},
                              {"accuracy", acc.to_json()}};
      {
        json h = {{"status", f.status}, {"folder", f.rel}};
        if (f.status == "INVALID" || f.status == "failed" || f.status == "not available") h["reason"] = f.reason;
        else if (f.usable()) {
          Cell c = frame_time_cell(f);
          if (c.available) h["frame"] = c.to_json();
        }
        if (acc.checked) h["accuracy"] = acc.text();
        headline[st.id]["mappings"][mode] = h;
      }
      folders.emplace(mode, std::move(f));
    }
    md += "\nOnly complete runs enter the tables; a partial run (interrupted), a failed mapping or one that breaks the study's accuracy "
          "gates (INVALID) is listed here and nowhere averaged in.";
    if (!st.accuracy.empty()) {
      md += " Gates (`" + context.value("plan", std::string("the plan")) + "`): ";
      bool first = true;
      for (const AccuracyGate& g : st.accuracy) {
        if (!g.max && g.max_of.empty()) continue;  // shown only
        md += (first ? "" : "; ") + g.label + " ≤ " +
              (g.max ? fmt::format("{:g}", *g.max)
                     : (g.factor == 1 ? "" : fmt::format("{:g} × ", g.factor)) + g.max_of + (g.slack == 0 ? "" : fmt::format(" + {:g}", g.slack)));
        first = false;
      }
      md += ".";
    }
    md += "\n\n";
    std::vector<std::string> study_notes = accuracy_disagreements(checks, st);
    // The partitioner's mapping is often one of the fixed ones: then its column is that mapping run
    // again, not a second result.
    if (auto pit = folders.find("partitioned"); pit != folders.end() && pit->second.summary.contains("assignment")) {
      for (const auto& [mode, f] : folders) {
        if (mode == "partitioned" || !f.summary.contains("assignment")) continue;
        if (f.summary["assignment"] == pit->second.summary["assignment"]) {
          study_notes.push_back(fmt::format("The partitioner chose the {} mapping: the \"partitioned\" column is that mapping run again, so the two "
                                            "columns are one result measured twice and their difference is run-to-run variation.",
                                            mode));
          sj["partitioned_equals"] = mode;
          break;
        }
      }
    }
    for (const auto& n : study_notes) md += "- " + n + "\n";
    if (!study_notes.empty()) md += "\n";
    sj["notes"] = study_notes;

    // ---- Table I ----
    md += "## Table I — " + st.title + " workload per functional block (callgrind)\n\n";
    fs::path pdir = sdir / "profile";
    std::string pstatus = "not run (`--no-profile` or profiling disabled in the plan)";
    if (fs::exists(pdir / "status.json")) {
      json ps = load_json_file(pdir / "status.json");
      pstatus = ps.value("status", std::string("?")) + (ps.contains("note") ? ": " + ps["note"].get<std::string>() : "");
    }
    if (fs::exists(pdir / "profile.json") && pstatus.rfind("complete", 0) == 0) {
      Profile prof = Profile::load((pdir / "profile.json").string());
      cg::Table1 t1 = cg::table1(prof, (pdir / "profile.json").string());
      std::string ours = cg::table1_markdown(t1, "Table I (ours)");
      // Demote the writer's headings under ours.
      std::string demoted;
      for (std::size_t p = 0; p < ours.size();) {
        std::size_t e = ours.find('\n', p);
        std::string line = ours.substr(p, e == std::string::npos ? std::string::npos : e - p + 1);
        if (line.rfind("# ", 0) == 0) line = "";
        else if (line.rfind("## ", 0) == 0) line = "###" + line.substr(2);
        demoted += line;
        p = e == std::string::npos ? ours.size() : e + 1;
      }
      md += "Profile: `" + fs::relative(pdir / "profile.json", out).string() + "` (" + std::to_string(prof.meta.value("frames", 0)) +
            " frames under callgrind; command in its meta).\n\n" + demoted + "\n";
      if (!st.table1_paper.empty()) {
        std::string cmp = "### Per group, beside the paper's " + st.table1_source + "\n\n| FB group (ours) | paper's group | CPU workload % (ours) | (paper) | cache reads % (ours) | (paper) | cache writes % (ours) | (paper) |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
        std::string csv = "group,paper_group,cpu_pct,paper_cpu_pct,reads_pct,paper_reads_pct,writes_pct,paper_writes_pct,source\n";
        double best = -1, bestp = -1;
        for (const auto& pg : st.table1_paper) {
          const cg::TableRow* row = nullptr;
          for (const auto& g : t1.groups)
            if (g.name == pg.group) row = &g;
          auto o = [&](double v) { return row ? fmt::format("{:.2f}", v) : std::string("—"); };
          cmp += fmt::format("| {} | {} | {} | {:.2f} | {} | {:.2f} | {} | {:.2f} |\n", pg.group, pg.paper_group, o(row ? row->cpu_pct : 0), pg.cpu,
                             o(row ? row->reads_pct : 0), pg.reads, o(row ? row->writes_pct : 0), pg.writes);
          csv += fmt::format("\"{}\",\"{}\",{},{},{},{},{},{},\"{}\"\n", pg.group, pg.paper_group, row ? fmt::format("{:.4f}", row->cpu_pct) : "", pg.cpu,
                             row ? fmt::format("{:.4f}", row->reads_pct) : "", pg.reads, row ? fmt::format("{:.4f}", row->writes_pct) : "", pg.writes,
                             fs::relative(pdir / "profile.json", out).string());
          if (row && row->cpu_pct > best) best = row->cpu_pct, sf.biggest_group_ours = pg.group;
          if (pg.cpu > bestp) bestp = pg.cpu, sf.biggest_group_paper = pg.group;
        }
        md += cmp + "\n";
        write_file_atomic(tables_dir / ("table-i-" + slug(st.id) + ".md"), "## Table I — " + st.title + "\n\n" + demoted + "\n" + cmp);
        write_file_atomic(tables_dir / ("table-i-" + slug(st.id) + ".csv"), csv);
      } else {
        md += "The paper has no Table I for this algorithm (its Table I profiles RatSLAM only).\n\n";
        write_file_atomic(tables_dir / ("table-i-" + slug(st.id) + ".md"), "## Table I — " + st.title + "\n\n" + demoted);
      }
      write_file_atomic(tables_dir / ("table-i-" + slug(st.id) + ".blocks.csv"), cg::table1_csv(t1));
      sj["table1"] = cg::table1_json(t1);
    } else {
      md += "Not available: " + pstatus + ".\n\n";
    }

    // ---- Tables IV–VII ----
    const TableSpec* first_table = nullptr;
    for (const TableSpec& ts : plan.tables) {
      if (ts.study != st.id) continue;
      if (!first_table) first_table = &ts;
      std::optional<Profile> paper = load_paper(plan, ts);
      BuiltTable bt;
      if (ts.measured_here) {
        bt = build_table(ts, folders, paper ? &*paper : nullptr);
        bt.notes.insert(bt.notes.end(), study_notes.begin(), study_notes.end());
      } else if (paper) {
        // Another platform's table: its published values only, never this machine's cells beside them.
        bt = build_paper_table(ts, *paper);
        bt.notes.push_back("Measured on " + ts.paper_platform + ", not here: this machine's cells are in the tables measured on " + platform.name +
                           "; the partitioner's predictions for this platform, from its published profile, are in `reproduce --paper` "
                           "(\"The partitioner's decisions on the paper's platforms\").");
      } else {
        continue;
      }
      TableFiles tf = write_table_files(bt, tables_dir, out);
      md += "## " + ts.id + " — " + ts.title + "\n\n" + table_markdown(bt) + "\nFiles: `" + tf.md + "`, `" + tf.csv + "`, `" + tf.tex + "`, `" + tf.json +
            "` (every cell with the records and runs it came from).\n\n";
      sj["tables"][ts.id] = table_json(bt);
    }

    // ---- Predicted versus measured ----
    md += "## Predicted (partitioner) versus measured (executor)\n\n";
    MeasuredProfile mp = measured_profile(sdir, st.modes, out, true, &st);
    const RunFolder* any = nullptr;
    for (const auto& [m, f] : folders)
      if (f.usable() && fs::exists(f.dir / "graph.json")) any = &f;
    if (!any || mp.used.empty()) {
      md += "Not available: no complete run to take block times from.\n\n";
    } else {
      try {
        Graph g = Graph::load((any->dir / "graph.json").string());
        partition::BuildOptions bo;
        bo.profile_where = "measured profile";
        partition::Problem p = partition::build_problem(g, mp.profile, platform, bo);
        partition::Options po;
        po.model = partition::parse_model(st.partition_model);
        po.objective = partition::Objective::Latency;
        md += "Block times for the model: the mean per invocation over the first half of each mapping's complete runs (" +
              fmt::format("{}", fmt::join(mp.used, "; ")) +
              "); measured: the other half (all runs when there is one; the partitioner's mapping never fed the model). "
              "Predicted frame = the sync schedule's expected latency (blocks weighted by how often they run, plus modelled transfers); "
              "measured frame = Σ block and transfer times per frame.\n\n";
        md += "| mapping | block | unit | predicted ms | measured ms (± std over runs, n) | error % |\n|---|---|---|---:|---:|---:|\n";
        std::string csv = "mapping,block,unit,predicted_ms,measured_ms,measured_std_ms,n_runs,error_pct,source_records,source_runs\n";
        json pj = json::object();
        for (const auto& [mode, f0] : folders) {
          if (!f0.usable()) continue;
          RunFolder f = mode == "partitioned" ? f0 : subset(f0, check_runs(f0));
          Mapping m = Mapping::load((f.dir / "mapping.json").string());
          partition::Summary s;
          s.solver = "given";
          s.assignment = partition::assignment_from(p, m, (f.dir / "mapping.json").string());
          partition::finish_summary(p, po, s);
          for (const auto& task : s.schedule.tasks) {
            const std::string& b = p.blocks[task.block];
            Cell c = block_invocation_cell(f, b);
            double pred = task.end - task.start;
            double err = c.available && c.mean > 0 ? (pred - c.mean) / c.mean * 100 : NAN;
            md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", mode, b, p.units[task.unit].id, fmt_ms(pred),
                              c.available ? fmt::format("{} ± {} ({})", fmt_ms(c.mean), fmt_ms(c.std), c.n_runs) : "—", pct(err));
            csv += fmt::format("{},{},{},{:.6f},{},{},{},{},{},\"{}\"\n", mode, b, p.units[task.unit].id, pred, c.available ? fmt::format("{:.6f}", c.mean) : "",
                               c.available ? fmt::format("{:.6f}", c.std) : "", c.n_runs, std::isnan(err) ? "" : fmt::format("{:.3f}", err),
                               f.rel + "/records.csv", fmt::format("{}", fmt::join(f.complete_runs, " ")));
          }
          Cell fc = frame_time_cell(f);
          double err = fc.available && fc.mean > 0 ? (s.eval.latency_ms - fc.mean) / fc.mean * 100 : NAN;
          md += fmt::format("| **{}** | **per frame** | | **{}** | **{}** | **{}** |\n", mode, fmt_ms(s.eval.latency_ms),
                            fc.available ? fmt::format("{} ± {} ({})", fmt_ms(fc.mean), fmt_ms(fc.std), fc.n_runs) : "—", pct(err));
          csv += fmt::format("{},frame,,{:.6f},{},{},{},{},{},\"{}\"\n", mode, s.eval.latency_ms, fc.available ? fmt::format("{:.6f}", fc.mean) : "",
                             fc.available ? fmt::format("{:.6f}", fc.std) : "", fc.n_runs, std::isnan(err) ? "" : fmt::format("{:.3f}", err),
                             f.rel + "/records.csv", fmt::format("{}", fmt::join(f.complete_runs, " ")));
          pj[mode] = {{"predicted_frame_ms", s.eval.latency_ms}, {"measured_frame", fc.to_json()}, {"error_pct", std::isnan(err) ? json(nullptr) : json(err)}};
        }
        write_file_atomic(tables_dir / ("predicted-vs-measured-" + slug(st.id) + ".csv"), csv);
        md += "\nFile: `tables/predicted-vs-measured-" + slug(st.id) + ".csv`.";
        if (fs::exists(sdir / "partitioned.mapping.json")) md += " The partitioner's mapping: `" + st.id + "/partitioned.mapping.json`.";
        md += "\n\n";
        sj["predicted_vs_measured"] = pj;
      } catch (const std::exception& e) {
        md += std::string("Not available: ") + e.what() + "\n\n";
      }
    }

    // ---- the out-of-sample validation (issue 17, item 2) ----
    if (st.validate) {
      md += "## Out-of-sample validation of the partitioner (`adequa validate`)\n\n";
      const fs::path vdir = sdir / "validate";
      std::error_code ec;
      if (fs::is_regular_file(vdir / "validate.json", ec)) {
        try {
          json v = load_json_file(vdir / "validate.json");
          md += validate_markdown(v, st.id + "/validate");
          sj["validate"] = {{"folder", st.id + "/validate"}, {"metrics", v.value("metrics", json::object())}, {"regret", v.value("regret", json())},
                            {"predicted_optimum_within_best_ci", v.value("predicted_optimum_within_best_ci", json())},
                            {"chosen", v.value("chosen", json())}, {"best", v.value("best", json())}, {"failed", v.value("failed", 0)}};
        } catch (const std::exception& e) {
          md += std::string("Not readable: ") + e.what() + "\n\n";
          res.failed.push_back(st.id + "/validate: " + e.what());
        }
      } else if (fs::is_regular_file(vdir / "status.json", ec)) {
        json stj = load_json_file(vdir / "status.json");
        const std::string note = stj.value("note", std::string("no reason recorded"));
        md += "**FAILED**: " + note + "\n\n";
        res.failed.push_back(st.id + "/validate: " + note);
      } else {
        md += "Not run in this folder (`--no-validate`, or a `--only` run of other steps).\n\n";
      }
    }

    // ---- Fig. 7 ----
    std::vector<TableRowSpec> rows;
    if (first_table) rows = first_table->rows;
    else if (any) {
      Graph g = Graph::load((any->dir / "graph.json").string());
      for (const auto& b : g.blocks)
        if (!b.io) rows.push_back({b.id, b.group, "", {b.id}});
    }
    md += "## Fig. 7 — speed-up per block and time per frame, per mapping\n\n";
    auto cpu_it = folders.find("cpu");
    if (cpu_it == folders.end() || !cpu_it->second.usable()) {
      md += "Not available: no complete single-core CPU run to compare against.\n\n";
    } else {
      json fig = {{"title", st.title + ": speed-up against single-core CPU, and time per frame"}, {"rows", json::array()}, {"series", json::array()}, {"frames", json::array()}};
      for (const auto& r : rows) fig["rows"].push_back(r.label);
      std::vector<std::string> all_blocks;
      for (const auto& r : rows) all_blocks.insert(all_blocks.end(), r.blocks.begin(), r.blocks.end());
      // Mappings in the plan's order (the tables' columns), not alphabetically.
      for (const std::string& mode : st.modes) {
        auto fit = folders.find(mode);
        if (fit == folders.end() || !fit->second.usable()) continue;
        const RunFolder& f = fit->second;
        Cell tot = block_time_cell(f, all_blocks);
        fig["frames"].push_back({{"label", mode}, {"ms", tot.mean}, {"std", tot.std}, {"ci95", std::isnan(tot.ci95) ? json(nullptr) : json(tot.ci95)},
                                 {"source", tot.source}});
        if (mode == "cpu") continue;
        json vals = json::array(), ratios = json::array(), sources = json::array();
        for (const auto& r : rows) {
          Cell a = block_time_cell(f, r.blocks), b = block_time_cell(cpu_it->second, r.blocks);
          bool ok = a.available && b.available && a.mean > 0;
          vals.push_back(ok ? json(acceleration_pct(a.mean, b.mean)) : json(nullptr));
          ratios.push_back(ok ? json(b.mean / a.mean) : json(nullptr));
          // Each bar names the records of both times it divides (traceable like the tables' cells).
          sources.push_back(ok ? json{{"of", a.source}, {"of_ms", a.mean}, {"vs", b.source}, {"vs_ms", b.mean}} : json(nullptr));
        }
        fig["series"].push_back({{"label", mode + " vs cpu (ours)"}, {"values", vals}, {"speedup", ratios}, {"sources", sources}});
      }
      for (const TableSpec& ts : plan.tables) {
        if (ts.study != st.id) continue;
        std::optional<Profile> paper = load_paper(plan, ts);
        if (!paper) continue;
        BuiltTable bt = build_paper_table(ts, *paper);
        for (std::size_t k = 0; k < ts.accels.size(); ++k) {
          json vals = json::array(), ratios = json::array();
          for (std::size_t i = 0; i < rows.size() && i < bt.rows.size(); ++i) {
            const auto& pa = bt.rows[i].paper_acc[k];
            vals.push_back(pa ? json(*pa) : json(nullptr));
            ratios.push_back(pa && *pa < 100 ? json(100.0 / (100.0 - *pa)) : json(nullptr));  // (1 - t/t_base) x 100 -> t_base / t
          }
          fig["series"].push_back({{"label", "paper " + ts.id + ": " + ts.accels[k].of + " vs " + ts.accels[k].vs},
                                   {"values", vals},
                                   {"speedup", ratios},
                                   {"paper", true}});
        }
        if (!bt.rows.empty() && bt.rows.back().is_total)
          for (std::size_t c = 0; c < ts.columns.size(); ++c)
            if (bt.rows.back().paper[c]) fig["frames"].push_back({{"label", "paper " + ts.id + " " + ts.columns[c].mode}, {"ms", *bt.rows.back().paper[c]}, {"std", 0}, {"paper", true}});
      }
      fs::path png = fig_dir / ("fig7-" + slug(st.id) + ".png");
      write_file_atomic(fig_dir / ("fig7-" + slug(st.id) + ".json"), dump_pretty(fig));
      bool ok = run_plot("fig7", fig, png);
      md += ok ? "![Fig. 7](figures/fig7-" + slug(st.id) + ".png)\n\n" : "The plot could not be drawn (python3/matplotlib missing); data: `figures/fig7-" + slug(st.id) + ".json`.\n\n";
      md += "Left: speed-up t_cpu / t of each mapping against our single-core CPU run, per row, on a log axis (1× drawn; below it the "
            "mapping is slower); the paper's markers are its CPU-GPU against its multi-core CPU (the paper's Fig. 7 compares the same two of its "
            "columns). Right: time per frame of each mapping in the tables' order, log axis, with the 95 % confidence interval over run means; "
            "the paper's values as markers. Data: `figures/fig7-" + slug(st.id) + ".json` "
            "(each of our bars with the records, runs and blocks of both times it comes from; the paper's from `profiles/paper/`).\n\n";
    }

    // ---- Growth ----
    {
      std::string gmode = st.growth ? st.growth->mode : "cpu";
      auto it = folders.find(gmode);
      md += "## Growth — per-frame time of each block over the run\n\n";
      if (it == folders.end() || !it->second.usable()) {
        md += "Not available: no complete " + gmode + " run.\n\n";
      } else {
        const RunFolder& f = it->second;
        int run = f.complete_runs.back();
        std::string why;
        std::map<std::int64_t, double> xs;
        std::string xlabel = "frame";
        if (st.growth) {
          xs = growth_x(*st.growth, f.dir, &why);
          xlabel = st.growth->label;
        }
        std::map<std::string, std::map<std::int64_t, double>> per_block;
        std::map<std::int64_t, double> frame_sum;
        for (const auto& r : f.rows) {
          if (r.run != run || r.transfer()) continue;
          bool listed = rows.empty();
          for (const auto& rr : rows) listed |= std::find(rr.blocks.begin(), rr.blocks.end(), r.block) != rr.blocks.end();
          if (!listed) continue;
          per_block[r.block][r.frame] += r.ms();
          frame_sum[r.frame] += r.ms();
        }
        if (st.growth && xs.empty()) {
          md += "The x axis (" + xlabel + ") is not available: " + why + "; plotted against the frame index instead.\n\n";
          xlabel = "frame";
        }
        auto xof = [&](std::int64_t fr) { return xlabel == "frame" ? double(fr) : value_at(xs, fr); };
        json gj = {{"title", st.title + ": per-frame time (" + gmode + ", run " + std::to_string(run) + ")"}, {"xlabel", xlabel}, {"ylabel", "ms per frame"}, {"series", json::array()},
                   {"source", {{"records", f.rel + "/records.csv"}, {"run", run}, {"y", "per frame, the block's summed time (ms) in that run"},
                               {"x", xlabel == "frame" ? std::string("frame index") : f.rel + "/" + st.growth->file}}}};
        for (const auto& [b, m] : per_block) {
          json x = json::array(), y = json::array();
          for (const auto& [fr, v] : m) x.push_back(xof(fr)), y.push_back(v);
          gj["series"].push_back({{"label", b}, {"x", x}, {"y", y}});
        }
        std::vector<double> sx, sy;
        for (const auto& [fr, v] : frame_sum) sx.push_back(xof(fr)), sy.push_back(v);
        double sl = slope(sx, sy);
        sf.growth_label = xlabel;
        sf.growth_slope = sl * 1000;
        std::size_t q = sy.size() / 4;
        if (q > 0) {
          double a = 0, b = 0;
          for (std::size_t i = 0; i < q; ++i) a += sy[i], b += sy[sy.size() - 1 - i];
          sf.first_q = a / double(q);
          sf.last_q = b / double(q);
        }
        gj["fit"] = {{"slope_ms_per_1000", sl * 1000}};
        fs::path png = fig_dir / ("growth-" + slug(st.id) + ".png");
        write_file_atomic(fig_dir / ("growth-" + slug(st.id) + ".json"), dump_pretty(gj));
        bool ok = run_plot("growth", gj, png);
        md += ok ? "![growth](figures/growth-" + slug(st.id) + ".png)\n\n" : "(plot not drawn; data in `figures/growth-" + slug(st.id) + ".json`)\n\n";
        md += fmt::format("Sum of the blocks: least-squares slope {} ms per 1000 {}; mean {} ms per frame over the first quarter of the frames, {} ms over the last quarter "
                          "(from `{}/records.csv`, run {}).\n\n",
                          pct(sl * 1000), xlabel == "frame" ? "frames" : xlabel, fmt_ms(sf.first_q), fmt_ms(sf.last_q), f.rel, run);
      }
    }

    // ---- CPU load (Figs. 8–9) and power ----
    md += "## CPU load over the run (the paper's Figs. 8–9)\n\n";
    {
      unsigned hw = context.contains("machine") ? context["machine"].value("cores", 1u) : 1u;
      std::string figs, tab = "| mapping | load per core, mean % (`cpu_load.csv`) | process CPU load, mean % of " + std::to_string(hw) +
                              " hardware threads | unit busy % (from records) |\n|---|---|---:|---|\n";
      std::string power = "| mapping | source | mean W | mJ per frame |\n|---|---|---:|---:|\n";
      // One figure for the study, one panel per mapping, one line per core in each panel (one
      // python start instead of one per mapping).
      const std::string fig_base = "cpu-load-" + slug(st.id);
      json lj = {{"title", st.title + ": CPU load per core (/proc/stat, whole machine)"}, {"panels", json::array()}};
      for (const auto& [mode, f] : folders) {
        if (!f.usable()) continue;
        int run = f.complete_runs.back();
        // Per core: the samples of the last complete run that has any, one line per core.
        std::string per_core = "—";
        {
          const std::string rel_csv = f.rel + "/cpu_load.csv";
          std::string why;
          if (fs::exists(f.dir / "cpu_load.json")) {
            json cj = load_json_file(f.dir / "cpu_load.json");
            if (!cj.value("available", true)) why = "/proc/stat could not be read while the runs ran (" + cj.value("reason", std::string("?")) + ")";
          }
          std::vector<CpuLoadRow> rows_cl;
          if (why.empty() && fs::exists(f.dir / "cpu_load.csv")) rows_cl = parse_cpu_load_csv(read_text_file(f.dir / "cpu_load.csv"), (f.dir / "cpu_load.csv").string());
          else if (why.empty()) why = "no `" + rel_csv + "` (the folder was made without the per-core sampler)";
          int load_run = -1;
          for (int r : f.complete_runs)
            for (const auto& x : rows_cl)
              if (x.run == r) load_run = r;
          if (why.empty() && load_run < 0) why = "`" + rel_csv + "` has no sample of a complete run (runs shorter than one tick of the counters)";
          if (!why.empty()) {
            figs += "- **" + mode + "**: per-core load not recorded: " + why + "; no panel drawn.\n";
          } else {
            std::map<std::string, std::pair<json, json>> by_cpu;
            std::map<std::string, std::pair<double, int>> mean;
            for (const auto& x : rows_cl) {
              if (x.run != load_run) continue;
              by_cpu[x.cpu].first.push_back(x.time_s);
              by_cpu[x.cpu].second.push_back(x.busy_pct);
              mean[x.cpu].first += x.busy_pct;
              mean[x.cpu].second += 1;
            }
            json panel = {{"title", mode + " (run " + std::to_string(load_run) + ")"}, {"mode", mode},
                          {"source", fmt::format("{} run {}", rel_csv, load_run)}, {"records", rel_csv}, {"run", load_run}, {"series", json::array()}};
            per_core.clear();
            for (const auto& [cpu, ty] : by_cpu) {
              panel["series"].push_back({{"label", cpu}, {"t", ty.first}, {"y", ty.second}});
              per_core += fmt::format("{}{} {:.1f}", per_core.empty() ? "" : ", ", cpu, mean[cpu].first / std::max(1, mean[cpu].second));
            }
            per_core += fmt::format(" (run {})", load_run);
            lj["panels"].push_back(panel);
            figs += fmt::format("- **{}**: panel from `{}`, run {}, {} sample(s) per core.\n", mode, rel_csv, load_run,
                                by_cpu.empty() ? 0 : by_cpu.begin()->second.first.size());
          }
        }
        // Process CPU time over wall time (the whole process, all threads), last complete run.
        fs::path lf = f.dir / "cpu_load" / ("run-" + std::to_string(run) + ".csv");
        double mean_load = NAN;
        if (fs::exists(lf)) {
          std::string text = read_text_file(lf);
          std::vector<std::pair<double, double>> pts;  // wall s, cpu s
          std::size_t p = text.find('\n');
          while (p != std::string::npos && p + 1 < text.size()) {
            std::size_t e = text.find('\n', p + 1);
            std::string line = text.substr(p + 1, e == std::string::npos ? std::string::npos : e - p - 1);
            p = e;
            auto c1 = line.find(','), c2 = line.rfind(',');
            if (c1 == std::string::npos || c2 == c1) continue;
            pts.push_back({std::stod(line.substr(c1 + 1, c2 - c1 - 1)) * 1e-9, std::stod(line.substr(c2 + 1)) * 1e-9});
          }
          if (pts.size() > 1 && pts.back().first > pts.front().first)
            mean_load = 100.0 * (pts.back().second - pts.front().second) / (pts.back().first - pts.front().first) / double(std::max(1u, hw));
        }
        std::string busy_txt;
        double wall_ms = 0;
        {
          std::int64_t t0 = -1, t1 = 0;
          for (const auto& r : f.rows)
            if (r.run == run) t0 = t0 < 0 ? r.start_ns : std::min(t0, r.start_ns), t1 = std::max(t1, r.end_ns);
          wall_ms = t0 < 0 ? 0 : double(t1 - t0) * 1e-6;
        }
        std::map<std::string, double> busy_ms;
        for (const auto& r : f.rows)
          if (r.run == run && !r.transfer()) busy_ms[r.unit] += r.ms();
        for (const auto& [u, b] : busy_ms) busy_txt += fmt::format("{} {:.1f} % ", u, wall_ms > 0 ? 100 * b / wall_ms : 0.0);
        tab += fmt::format("| {} | {} | {} | {} |\n", mode, per_core, pct(mean_load), busy_txt);
        // Power: RAPL when the session could read it, else the platform's power model.
        Cell fc = frame_time_cell(f);
        if (fs::exists(f.dir / "power.json")) {
          json pj = load_json_file(f.dir / "power.json");
          double w = pj.value("mean_w", 0.0);
          power += fmt::format("| {} | measured: {} | {:.2f} | {} |\n", mode, pj.value("source", std::string("RAPL")), w, fc.available ? fmt::format("{:.2f}", w * fc.mean) : "—");
        } else {
          double p_w = 0;
          bool figures = false;
          for (const auto& u : platform.units) {
            figures |= u.power_active_w > 0 || u.power_idle_w > 0;
            double share = wall_ms > 0 ? std::min(1.0, busy_ms[u.id] / wall_ms) : 0;
            p_w += share * u.power_active_w + (1 - share) * u.power_idle_w;
          }
          if (figures)
            power += fmt::format("| {} | model (platform power_w × unit busy share; not measured) | {:.2f} | {} |\n", mode, p_w,
                                 fc.available ? fmt::format("{:.2f}", p_w * fc.mean) : "—");
          else
            power += fmt::format("| {} | not available: no readable powercap/RAPL counters here and the platform file gives no power figures | — | — |\n", mode);
        }
      }
      bool any_usable = false;
      for (const auto& [mode, f] : folders) any_usable |= f.usable();
      if (!any_usable) {
        md += "Not available: no complete run of any mapping (see Runs above).\n\n## Power\n\nNot available: no complete run of any mapping.\n\n";
      } else {
        md += "One panel per mapping, one line per core, as in the paper's Figs. 8–9: the busy share of each core in 100 ms intervals, "
              "from the per-cpu counters of /proc/stat read by a sampler thread while each run ran (`<mapping>/cpu_load.csv`: run, time_s, cpu, busy_pct; "
              "how it was sampled: `<mapping>/cpu_load.json`). These counters cover the whole machine, so other processes' load is included; "
              "the process column below is this run's own share. time_s counts from the run's start, warm-up frames included.\n\n";
        if (!lj["panels"].empty()) {
          write_file_atomic(fig_dir / (fig_base + ".json"), dump_pretty(lj));
          bool ok = run_plot("cpu_load", lj, fig_dir / (fig_base + ".png"));
          md += ok ? "![CPU load per core, one panel per mapping](figures/" + fig_base + ".png)\n\n"
                   : "The plot could not be drawn (python3/matplotlib missing). ";
          md += "Plotted data: `figures/" + fig_base + ".json` (each panel names its file and run).\n\n";
        } else {
          md += "No figure: no mapping has per-core samples (see below).\n\n";
        }
        md += figs + "\n" + tab +
              "\nProcess CPU load: CPU time of the whole process over wall time between frames (`<mapping>/cpu_load/run-N.csv`, last complete run), "
              "100 % = every hardware thread busy; unit busy %: share of the run's span in which a block ran on the unit (records.csv). "
              "The paper's Figs. 8–9 show its laptop and Jetson; ours is this machine's, so only the shape compares.\n\n";
        md += "## Power\n\n" + power + "\n";
      }
    }

    // ---- facts for the discussion ----
    {
      auto fcell = [&](const char* m) -> Cell {
        auto it = folders.find(m);
        if (it == folders.end() || !it->second.usable()) return Cell{};
        std::vector<std::string> bl;
        for (const auto& r : rows) bl.insert(bl.end(), r.blocks.begin(), r.blocks.end());
        return bl.empty() ? frame_time_cell(it->second) : block_time_cell(it->second, bl);
      };
      auto fc = [&](const char* m) -> double {
        Cell c = fcell(m);
        return c.available ? c.mean : NAN;
      };
      sf.frame_cpu = fc("cpu");
      sf.frame_multi = fc("multicore");
      sf.runs_cpu = fcell("cpu").per_run;
      sf.runs_multi = fcell("multicore").per_run;
      if (!sf.runs_cpu.empty() && !sf.runs_multi.empty()) {
        const WelchTest w = welch_t_test(sf.runs_multi, sf.runs_cpu);
        sf.multi_verdict = compare_times(w);
        sf.multi_p = w.p;
      }
      for (const auto& [m, f] : folders)
        if (f.status == "INVALID") sf.invalid.push_back(m);
      for (const auto& [m, folder] : folders)
        if (double t = fc(m.c_str()); !std::isnan(t)) sf.frame_by_mapping[m] = t;
      sf.multi_acc = acceleration_pct(sf.frame_multi, sf.frame_cpu);
      auto ai = folders.find("accel");
      sf.accel_status = ai == folders.end() ? "not in the plan" : ai->second.status + (ai->second.reason.empty() ? "" : ": " + ai->second.reason);
      if (ai != folders.end() && ai->second.usable()) {
        auto mi = folders.find("multicore");
        for (const auto& r : rows) {
          Cell a = block_time_cell(ai->second, r.blocks);
          Cell b = mi != folders.end() ? block_time_cell(mi->second, r.blocks) : Cell{};
          if (a.available && b.available) sf.accel_rows.push_back({r.label, acceleration_pct(a.mean, b.mean)});
        }
      }
    }
    facts.push_back(sf);
    summary["studies"][st.id] = sj;
  }

  // ---- Discussion ----
  md += "# Discussion: which of the paper's conclusions hold here\n\n";
  md += "Generated from the figures above (this machine and this run; re-read it after a full-protocol run).\n\n";
  for (const auto& f : facts) {
    md += "**" + f.title + ".** ";
    if (!f.invalid.empty())
      md += fmt::format("**INVALID mappings, left out of every conclusion below: {}** (their runs broke the study's accuracy gates; see Runs). ",
                        fmt::join(f.invalid, ", "));
    if (!std::isnan(f.multi_acc)) {
      // The verdict is Welch's t test over the run means (alpha 0.05), not a threshold on the ratio.
      const std::string test = f.multi_verdict == "too few runs to test" ? "too few runs to test"
                                                                          : fmt::format("Welch's t test over the run means: p = {:.2g}", f.multi_p);
      md += fmt::format("Multi-core vs single-core CPU: {} → {} ms per frame over the paper's blocks, acceleration {} % ({}) — the paper's \"multi-core "
                        "hardly accelerates\" {}. ",
                        fmt_ms(f.frame_cpu), fmt_ms(f.frame_multi), pct(f.multi_acc), test,
                        f.multi_verdict == "slower"                      ? "holds (multi-core is significantly slower here)"
                        : f.multi_verdict == "no significant difference" ? "holds (no significant difference)"
                        : f.multi_verdict == "faster" && f.multi_acc < 10 ? "holds in size (significantly faster, but by under 10 %)"
                        : f.multi_verdict == "faster"                     ? "does not hold here (significantly faster: the data-parallel blocks gain from the second core)"
                                                                          : "cannot be tested with these runs");
    } else {
      md += "Multi-core vs single-core: not measured. ";
    }
    if (!std::isnan(f.first_q) && f.first_q > 0) {
      double ratio = f.last_q / f.first_q;
      md += fmt::format("Cost over the run: {} ms per frame in the first quarter, {} ms in the last ({}×; slope {} ms per 1000 {}) — {}. ", fmt_ms(f.first_q),
                        fmt_ms(f.last_q), fmt::format("{:.2f}", ratio), pct(f.growth_slope), f.growth_label == "frame" ? "frames" : f.growth_label,
                        ratio > 1.25 ? "it grows" : ratio < 0.8 ? "it falls" : "it stays about flat");
    }
    if (!std::isnan(f.frame_cpu))
      md += fmt::format("Against the paper's 33 ms real-time budget: {} ms per frame on one core ({})", fmt_ms(f.frame_cpu),
                        f.frame_cpu <= 33 ? "met" : "missed");
    if (!f.frame_by_mapping.empty()) {
      auto best = std::min_element(f.frame_by_mapping.begin(), f.frame_by_mapping.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
      if (best->first != "cpu" || std::isnan(f.frame_cpu))
        md += fmt::format("{}{} ms under the {} mapping, the fastest here ({})", std::isnan(f.frame_cpu) ? "Against the paper's 33 ms real-time budget: " : "; ",
                          fmt_ms(best->second), best->first, best->second <= 33 ? "met" : "missed");
      md += ". ";
    } else if (!std::isnan(f.frame_cpu)) {
      md += ". ";
    }
    if (!f.accel_rows.empty()) {
      std::vector<std::string> rows_acc;
      for (const auto& [r, a] : f.accel_rows) rows_acc.push_back(fmt::format("{} {} %", r, pct(a)));
      md += fmt::format("CPU+accelerator vs multi-core per row: {}. ", fmt::join(rows_acc, ", "));
    } else {
      md += "The accelerator conclusion (\"the GPU pays off for image/matching blocks, not the sequential map blocks\") cannot be tested here: CPU+accelerator " +
            f.accel_status + ". ";
    }
    if (!f.biggest_group_ours.empty())
      md += "Table I: the largest share of instructions is in " + f.biggest_group_ours + " here, in " + f.biggest_group_paper + " in the paper" +
            (f.biggest_group_ours == f.biggest_group_paper ? " (agrees)." : " (differs).");
    md += "\n\n";
  }
  md += "The paper's timings come from an i7 laptop with an MX110 and a Jetson TX1 on real datasets (New College, KITTI 07); ours from this "
        "machine on the datasets named above, with OpenCL on POCL (a CPU device) as the only accelerator, so absolute times are not comparable — "
        "the ratios and trends are what to compare.\n";

  {
    const std::map<std::string, std::string> label = {
        {"cpu", "single-core CPU"}, {"multicore", "multi-core CPU"}, {"accel", "CPU + accelerator"}, {"partitioned", "partitioner's mapping"}};
    std::vector<std::string> modes;
    for (const Study& st : plan.studies)
      for (const auto& m : st.modes)
        if (std::find(modes.begin(), modes.end(), m) == modes.end()) modes.push_back(m);
    std::string h = "| study |";
    for (const auto& m : modes) h += " " + (label.count(m) ? label.at(m) : m) + " |";
    h += "\n|---|";
    for (std::size_t i = 0; i < modes.size(); ++i) h += "---:|";
    h += "\n";
    for (const Study& st : plan.studies) {
      if (!headline.contains(st.id)) continue;
      h += "| " + st.title + " |";
      for (const auto& m : modes) {
        const json e = headline[st.id]["mappings"].value(m, json::object());
        std::string cell = "—";
        const std::string status = e.value("status", std::string());
        if (status == "INVALID") cell = "INVALID";
        else if (status == "failed" || status == "not available") cell = status;
        else if (e.contains("frame")) {
          const json& c = e["frame"];
          double ci = c.value("ci95_ms", json()).is_number() ? c["ci95_ms"].get<double>() : std::nan("");
          cell = std::isfinite(ci) ? fmt::format("{} ± {} ({})", fmt_ms(c["mean_ms"].get<double>()), fmt_ms(ci), c.value("n_runs", 0))
                                   : fmt::format("{} ({})", fmt_ms(c["mean_ms"].get<double>()), c.value("n_runs", 0));
        }
        h += " " + cell + " |";
      }
      h += "\n";
    }
    const json& proto = context.value("protocol", json::object());
    headline_md = h + fmt::format("\nms per frame: Σ of every block and transfer per frame, mean ± the 95 % confidence interval over "
                                  "the run means (n runs); protocol {} runs × {} frames; INVALID: broke an accuracy gate (see the Runs "
                                  "tables). Made by `{}`.\n",
                                  proto.value("runs", 0), proto.value("frames", 0), context.value("command", std::string("adequa reproduce")));
    write_file_atomic(tables_dir / "headline.md", headline_md);
    write_file_atomic(tables_dir / "headline.json", dump_pretty(json{{"format", "adequa.headline/1"}, {"studies", headline}}));
    const std::size_t at = md.find("@@HEADLINE@@");
    if (at != std::string::npos) md.replace(at, 12, "## Headline\n\n" + headline_md + "\nFile: `tables/headline.md`.\n\n");
    summary["headline"] = headline;
  }
  summary["invalid"] = res.invalid;
  summary["failed"] = res.failed;
  if (!res.invalid.empty() || !res.failed.empty()) {
    // The first thing a reader sees: which results are not results.
    std::string banner = "> **This reproduction did not pass its own checks.**\n";
    for (const auto& i : res.invalid) banner += "> - INVALID (accuracy): " + i + "\n";
    for (const auto& f : res.failed) banner += "> - FAILED: " + f + "\n";
    banner += "> Such mappings appear in no table, figure, model or conclusion.\n\n";
    const std::size_t at = md.find("\n\n", md.find("# Reproduction"));
    md.insert(at == std::string::npos ? 0 : at + 2, banner);
  }
  write_file_atomic(out / "report.md", md);
  write_file_atomic(out / "reproduce.json", dump_pretty(summary));
  res.report = out / "report.md";
  res.summary = summary;
  return res;
}

// ---- --paper ------------------------------------------------------------------------------------

ReproduceResult reproduce_paper(const fs::path& plan_file_in, const fs::path& out_in) {
  fs::path plan_file = plan_file_in.empty() ? source_dir() / "scenarios" / "reproduce.json" : plan_file_in;
  Plan plan = load_plan(plan_file, source_dir());
  fs::path out = out_in.empty() ? fs::path("results") / "paper" : out_in;
  ensure_writable_dir(out);
  out = fs::absolute(out).lexically_normal();
  const fs::path tables_dir = out / "tables", map_dir = out / "mappings";
  std::string md = "# The paper's tables, recomputed\n\n```sh\nadequa reproduce --paper --out " + out.string() +
                   "\n```\n\nEvery percentage below is recomputed from the paper's own times (acceleration % = (1 − t_accel / t_base) × 100); "
                   "the printed value is in brackets and marked ⚠ where the two differ by more than the print's rounding allows (0.02 points for two decimals, 0.5 for a whole number).\n\n";
  json summary = {{"format", "adequa.reproduce-paper/1"}, {"plan", plan_file.string()}, {"tables", json::object()}, {"partitions", json::array()}};
  int flagged = 0;
  for (const TableSpec& ts : plan.tables) {
    std::optional<Profile> paper = load_paper(plan, ts);
    if (!paper) continue;
    BuiltTable bt = build_paper_table(ts, *paper);
    TableFiles tf = write_table_files(bt, tables_dir, out);
    md += "## " + ts.id + " — " + ts.title + "\n\n" + table_markdown(bt) + "\nFiles: `" + tf.csv + "`, `" + tf.tex + "`.\n\n";
    summary["tables"][ts.id] = table_json(bt);
    flagged += int(bt.notes.size());
  }
  md += "## The partitioner's decisions on the paper's platforms\n\n";
  md += "| case | model | solver | mapping | predicted ms per frame | the paper's CPU-GPU version, predicted | optimal |\n|---|---|---|---|---:|---:|---|\n";
  for (const PaperPartition& pp : plan.paper_partitions) {
    Graph g = Graph::load(plan.resolve(pp.graph).string());
    Profile prof = Profile::load(plan.resolve(pp.profile).string());
    Platform plat = Platform::load(plan.resolve(pp.platform).string());
    partition::BuildOptions bo;
    bo.graph_where = pp.graph;
    bo.profile_where = pp.profile;
    bo.platform_where = pp.platform;
    partition::Problem p = partition::build_problem(g, prof, plat, bo);
    for (const std::string& model : pp.models) {
      const bool draw = model == pp.models.front();  // one Gantt chart per case
      partition::Options po;
      po.model = partition::parse_model(model);
      po.solver = partition::auto_solver(p, po);
      partition::Summary s = partition::solve(p, po);
      json inputs = {{"graph", pp.graph}, {"profile", pp.profile}, {"platform", pp.platform}};
      json mj = partition::mapping_json(p, s, po, inputs);
      ensure_writable_dir(map_dir);
      std::string name = slug(pp.name + "-" + model);
      write_file_atomic(map_dir / (name + ".mapping.json"), dump_pretty(mj));
      if (draw) run_plot("gantt", partition::gantt_data(p, s.schedule, pp.name + " (" + model + ")"), map_dir / (name + ".gantt.png"));
      std::string assign;
      for (std::size_t b = 0; b < s.assignment.size(); ++b) {
        if (g.blocks[b].io) continue;
        assign += (assign.empty() ? "" : ", ") + p.blocks[b] + "→" + p.units[s.assignment[b]].id;
      }
      std::string paper_pred = "—";
      if (!pp.paper_mapping.empty()) {
        // The one definition (executable block ids), read on the paper's graph.
        Mapping m = to_paper_graph(Mapping::load(plan.resolve(pp.paper_mapping).string()), g, pp.paper_mapping);
        partition::Summary ps;
        ps.solver = "given";
        ps.assignment = partition::assignment_from(p, m, pp.paper_mapping);
        partition::finish_summary(p, po, ps);
        paper_pred = fmt_ms(ps.eval.latency_ms);
      }
      md += fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", pp.name, model, s.solver, assign, fmt_ms(s.eval.latency_ms), paper_pred, s.optimal ? "yes" : "no");
      summary["partitions"].push_back({{"case", pp.name}, {"model", model}, {"solver", s.solver}, {"predicted_ms", s.eval.latency_ms},
                                       {"mapping", "mappings/" + name + ".mapping.json"}, {"optimal", s.optimal}});
    }
  }
  md += "\nMappings and Gantt charts: `mappings/`. Link and power figures of the paper's platforms are nominal (see `scenarios/`), the block "
        "times are the paper's; the copies the model adds are an upper estimate (the paper's CPU-GPU times already include its copies).\n";
  summary["flagged"] = flagged;
  write_file_atomic(out / "report.md", md);
  write_file_atomic(out / "reproduce-paper.json", dump_pretty(summary));
  ReproduceResult r;
  r.out = out;
  r.report = out / "report.md";
  r.summary = summary;
  return r;
}

}  // namespace adequa::report
