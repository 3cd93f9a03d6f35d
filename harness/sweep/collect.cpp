// `adequa sweep collect`: every complete result in one long-format table, the missing and failed
// jobs with their logs, a validation summary per group of jobs that differ only by mapping, and
// a plot per axis (sweep.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <fmt/format.h>

#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"
#include "harness/model/profile.hpp"
#include "harness/report/validate.hpp"
#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"
#include "partitioner/cost/problem.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::sweep {
namespace fs = std::filesystem;

const std::vector<std::string>& result_columns() {
  static const std::vector<std::string> c = {"job",    "algorithm", "preset", "extractor", "compat", "dataset", "seed",
                                             "mapping", "platform", "profile", "runs",     "frames", "warmup",  "model",
                                             "block",  "unit",      "statistic", "value"};
  return c;
}

namespace {

const char* kAxisColumns[] = {"algorithm", "preset", "extractor", "compat", "dataset", "seed", "mapping", "platform"};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string r = "\"";
  for (char c : s) r += c == '"' ? std::string("\"\"") : std::string(1, c);
  return r + "\"";
}

std::string text_of(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  return v.dump();
}

// A JSON string literal; the plain case (no quote, backslash or control character) without nlohmann.
std::string quoted(const std::string& s) {
  for (char c : s)
    if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20) return json(s).dump();
  std::string r;
  r.reserve(s.size() + 2);
  r += '"';
  r += s;
  r += '"';
  return r;
}

std::string num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : ""; }

// The job's constant part of a row: job id and axes and protocol, as CSV and as JSON text.
struct Prefix {
  std::string csv, json;
};

Prefix prefix_of(const json& rec) {
  const json& a = rec["axes"];
  const json& p = rec["spec"]["protocol"];
  std::vector<std::string> cells = {rec.value("id", "")};
  for (const char* k : kAxisColumns) cells.push_back(a.contains(k) ? text_of(a[k]) : "");
  cells.push_back(a.value("profile", false) ? "true" : "false");
  cells.push_back(text_of(p.value("runs", json())));
  cells.push_back(text_of(p.value("frames", json())));
  cells.push_back(text_of(p.value("warmup", json())));
  cells.push_back(text_of(p.value("model", json())));
  Prefix x;
  for (const auto& c : cells) {
    x.csv += csv_field(c) + ",";
    x.json += quoted(c) + ",";
  }
  return x;
}

// Streams the rows to results.csv and results.json (temporary files renamed on commit).
struct Sink {
  AtomicFile csv_file, js_file;
  std::string csv, js;
  std::size_t rows = 0;
  Sink(const fs::path& c, const fs::path& j) : csv_file(c), js_file(j) {}
  void flush(bool force = false) {
    if (force || csv.size() > (4u << 20)) csv_file.write(csv), csv.clear();
    if (force || js.size() > (4u << 20)) js_file.write(js), js.clear();
  }
  // One row; block and unit come as {CSV field, JSON string} pairs made once per block.
  void row(const Prefix& p, const std::pair<std::string, std::string>& block, const std::pair<std::string, std::string>& unit,
           const std::string& stat, double v) {
    if (!std::isfinite(v)) return;
    std::string n = num(v);
    csv += p.csv;
    csv += block.first;
    csv += ',';
    csv += unit.first;
    csv += ',';
    csv += stat;
    csv += ',';
    csv += n;
    csv += '\n';
    js += rows ? ",\n[" : "[";
    js += p.json;
    js += block.second;
    js += ',';
    js += unit.second;
    js += ",\"";
    js += stat;
    js += "\",";
    js += n;
    js += ']';
    ++rows;
    flush();
  }
};

std::pair<std::string, std::string> cell(const std::string& s) { return {csv_field(s), quoted(s)}; }

// Statistic names are plain words (n, mean, p95, Ir...): written unquoted in CSV and quoted as is in JSON.
void stat_rows(Sink& s, const Prefix& p, const std::string& block, const std::string& unit, const std::string& prefix, const json& st) {
  if (!st.is_object()) return;
  const auto b = cell(block), u = cell(unit);
  for (auto it = st.begin(); it != st.end(); ++it)
    if (it.value().is_number()) s.row(p, b, u, prefix + it.key(), it.value().get<double>());
}

// The mean frame time of a complete job (ms), NaN for callgrind jobs.
double frame_mean(const json& rec) {
  const json& st = rec["stats"];
  if (!st.contains("frame_ms") || !st["frame_ms"].is_object()) return std::nan("");
  return st["frame_ms"].value("mean", std::nan(""));
}


bool is_mode(const json& mapping) { return mapping == "cpu" || mapping == "multicore" || mapping == "accel"; }

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The validation of one group of jobs that differ only by mapping (validate.hpp's claim, on the
// sweep's results): the model fitted on the group's single-kind jobs (modes cpu, multicore, accel:
// per block and unit kind the mean time per invocation, the first job measuring a kind wins),
// every job's mapping predicted on it and compared with its measured frame time, the
// partitioner's choice on the fitted profile and its regret. Null when the group has no
// single-kind job.
json validate_group(const std::vector<const json*>& v, const fs::path& out) {
  std::vector<const json*> fit;
  for (const char* mode : {"cpu", "multicore", "accel"})
    for (const json* x : v)
      if ((*x)["axes"]["mapping"] == mode) fit.push_back(x);
  if (fit.empty()) return json();
  json res = {{"fit", json::array()}, {"source", "per block and unit kind the mean time per invocation of the group's single-kind jobs (the first job measuring a kind wins)"}};
  try {
    Profile prof;
    for (const json* x : fit) {
      res["fit"].push_back((*x)["id"]);
      const json& blocks = (*x)["blocks"];
      const double frames = (*x).value("frames_measured", 0.0);
      for (auto it = blocks.begin(); it != blocks.end(); ++it) {
        BlockProfile& b = prof.blocks[it.key()];
        b.group = it.value().value("group", "");
        const std::string kind = it.value().value("kind", "");
        if (kind.empty() || b.time_ms.count(kind)) continue;
        const json& t = it.value()["time_ms"];
        TimeEstimate e;
        e.mean = t.value("mean", 0.0);
        e.std = t.value("std", 0.0);
        e.n = t.value("n", std::size_t(0));
        if (t.contains("median")) e.detail["median"] = t["median"];
        b.time_ms[kind] = e;
        if (frames > 0) b.activation = std::min(1.0, double(e.n) / frames);
      }
    }
    const json& first = *v.front();
    Graph g = Graph::load((out / "jobs" / first["id"].get<std::string>() / "graph.json").string());
    Platform plat = Platform::load(first["platform"].get<std::string>());
    partition::BuildOptions bo;
    bo.split = false;
    bo.profile_where = "the fitted profile";
    partition::Problem prob = partition::build_problem(g, prof, plat, bo);
    partition::Options po;
    po.model = partition::parse_model(first.value("model", "sync"));
    po.objective = partition::Objective::Latency;
    std::vector<double> pa, ma, po_, mo;
    double best = std::nan("");
    std::string best_id;
    json per = json::object();
    for (const json* x : v) {
      const double measured = (*x)["frame_mean"].get<double>();
      if (!(measured >= best)) best = measured, best_id = (*x)["id"];
      double predicted = std::nan("");
      try {
        Mapping m;
        m.assignment = (*x)["assignment"].get<std::map<std::string, std::string>>();
        partition::Summary sm;
        sm.solver = "given";
        sm.assignment = partition::assignment_from(prob, m, (*x)["id"].get<std::string>());
        partition::finish_summary(prob, po, sm);
        predicted = sm.eval.latency_ms;
      } catch (const std::exception& e) {
        per[(*x)["id"].get<std::string>()] = {{"predict_error", e.what()}};
        continue;
      }
      const bool in_sample = std::find(fit.begin(), fit.end(), x) != fit.end();
      per[(*x)["id"].get<std::string>()] = {{"predicted_ms", predicted}, {"measured_ms", measured}, {"in_sample", in_sample},
                                              {"error_pct", finite_or_null((predicted - measured) / measured * 100)}};
      pa.push_back(predicted), ma.push_back(measured);
      if (!in_sample) po_.push_back(predicted), mo.push_back(measured);
    }
    auto metrics = [](const std::vector<double>& p, const std::vector<double>& m) {
      return json{{"n", p.size()}, {"mape_pct", finite_or_null(report::mape_pct(p, m))}, {"spearman", finite_or_null(report::spearman_rho(p, m))},
                  {"kendall_tau_b", finite_or_null(report::kendall_tau_b(p, m))}};
    };
    res["jobs"] = per;
    res["metrics"] = {{"all", metrics(pa, ma)}, {"out_of_sample", metrics(po_, mo)}};
    res["best"] = best_id;
    try {
      po.solver = partition::auto_solver(prob, po);
      partition::Summary sum = partition::solve(prob, po);
      Mapping choice = partition::to_mapping(prob, sum);
      json pj = {{"solver", po.solver}, {"predicted_ms", sum.eval.latency_ms}, {"assignment", choice.assignment}, {"job", nullptr}};
      for (const json* x : v)
        if ((*x)["assignment"] == json(choice.assignment)) {
          pj["job"] = (*x)["id"];
          pj["measured_ms"] = (*x)["frame_mean"];
          pj["regret"] = finite_or_null(report::regret((*x)["frame_mean"].get<double>(), best));
        }
      if (pj["job"].is_null()) pj["note"] = "the partitioner's choice is not among the sweep's mappings: no measured time";
      res["partitioner"] = pj;
    } catch (const std::exception& e) {
      res["partitioner"] = {{"error", e.what()}};
    }
  } catch (const std::exception& e) {
    res["error"] = e.what();
  }
  return res;
}

}  // namespace

CollectResult collect(const Sweep& s, const CollectOptions& o) {
  CollectResult r;
  const fs::path dir = s.out / "collect";
  ensure_writable_dir(dir);
  auto done = complete_ids(s.out);
  std::set<std::string> done_set(done.begin(), done.end());
  Sink sink(dir / "results.csv", dir / "results.json");
  for (std::size_t i = 0; i < result_columns().size(); ++i) sink.csv += (i ? "," : "") + result_columns()[i];
  sink.csv += "\n";
  sink.js = "{\"format\": \"adequa.sweep-results/1\", \"sweep\": " + json(s.name).dump() + ",\n\"columns\": " +
            json(result_columns()).dump() + ",\n\"rows\": [\n";
  json jobs_out = json::object();
  json missing = json::array(), failed = json::array();
  std::vector<json> records;
  std::error_code ec;
  for (const auto& j : s.jobs) {
    if (!done_set.count(j.id)) {
      const fs::path f = s.out / "failed" / (j.id + ".json");
      json e = {{"id", j.id}, {"index", j.index}, {"axes", j.axes}, {"log", (s.out / "logs" / (j.id + ".log")).string()}};
      if (fs::exists(f, ec)) {
        try {
          json x = load_json_file(f);
          e["reason"] = x.value("reason", "");
          e["log"] = x.value("log", e["log"].get<std::string>());
          e["host"] = x.value("host", "");
        } catch (const std::exception&) {
        }
        failed.push_back(e);
      } else {
        if (!fs::exists(e["log"].get<std::string>(), ec)) e["log"] = nullptr;
        missing.push_back(e);
      }
      continue;
    }
    json rec;
    try {
      rec = load_json_file(job_dir(s.out, j.id) / "job.json");
    } catch (const std::exception& x) {
      failed.push_back({{"id", j.id}, {"index", j.index}, {"axes", j.axes}, {"reason", std::string("unreadable job.json: ") + x.what()}});
      continue;
    }
    ++r.complete;
    rec["axes"] = j.axes;  // the labels of this sweep file (a result may be shared by two sweeps)
    rec["spec"]["protocol"] = j.spec["protocol"];
    const Prefix p = prefix_of(rec);
    const json& st = rec["stats"];
    if (st.contains("blocks"))
      for (auto it = st["blocks"].begin(); it != st["blocks"].end(); ++it) {
        const std::string unit = it.value().value("unit", "");
        stat_rows(sink, p, it.key(), unit, "", it.value()["time_ms"]);
        if (it.value().contains("device_ms")) stat_rows(sink, p, it.key(), unit, "device_", it.value()["device_ms"]);
      }
    if (st.contains("transfers"))
      for (auto it = st["transfers"].begin(); it != st["transfers"].end(); ++it) {
        stat_rows(sink, p, it.key(), "link", "", it.value()["time_ms"]);
        stat_rows(sink, p, it.key(), "link", "bytes_", it.value()["bytes"]);
      }
    if (st.contains("frame_ms")) stat_rows(sink, p, "frame", "", "", st["frame_ms"]);
    if (st.contains("frame_span_ms")) stat_rows(sink, p, "frame_span", "", "", st["frame_span_ms"]);
    if (st.contains("profile"))  // callgrind jobs: events per block
      for (auto it = st["profile"].begin(); it != st["profile"].end(); ++it) {
        if (it.value().contains("events")) stat_rows(sink, p, it.key(), "callgrind", "", it.value()["events"]);
        if (it.value().contains("calls")) sink.row(p, cell(it.key()), cell("callgrind"), "calls", it.value()["calls"].get<double>());
        if (it.value().contains("time_ms")) {
          for (auto t = it.value()["time_ms"].begin(); t != it.value()["time_ms"].end(); ++t) {
            if (t.value().is_object()) sink.row(p, cell(it.key()), cell(t.key()), "estimated_ms", t.value().value("mean", std::nan("")));
            else if (t.value().is_number()) sink.row(p, cell(it.key()), cell(t.key()), "estimated_ms", t.value().get<double>());
          }
        }
      }
    jobs_out[j.id] = {{"axes", j.axes}, {"folder", job_dir(s.out, j.id).string()}, {"host", rec.value("host", "")},
                      {"wall_s", rec.value("wall_s", 0.0)}, {"outputs_hash", rec["outputs"].value("hash", "")},
                      {"outputs", rec["outputs"].value("summary", json::object())}, {"runs_complete", st.value("runs_complete", 0)}};
    if (o.validate || o.plots) {
      const bool span = j.spec["protocol"].value("model", "sync") == "async";
      json small = {{"id", j.id}, {"axes", j.axes}, {"frame_mean", span && st.contains("frame_span_ms") ? st["frame_span_ms"].value("mean", std::nan("")) : frame_mean(rec)},
                    {"assignment", j.spec["mapping"]["assignment"]}, {"platform", j.spec["platform"]},
                    {"model", j.spec["protocol"].value("model", "sync")}};
      if (is_mode(j.axes["mapping"]) && st.contains("blocks")) {
        small["blocks"] = st["blocks"];
        small["frames_measured"] = double(st.value("runs_complete", 0)) * st.value("frames_run", 0.0);
      }
      records.push_back(small);
    }
  }
  r.rows = sink.rows;
  r.failed = failed.size();
  r.missing = missing.size();
  sink.js += "\n],\n\"jobs\": " + jobs_out.dump() + "}\n";
  sink.flush(true);
  sink.csv_file.commit();
  sink.js_file.commit();

  // Validation summary: jobs equal on every axis but the mapping, ranked by measured frame time.
  json groups = json::array();
  if (o.validate) {
    std::map<std::string, std::vector<const json*>> by;
    for (const auto& rec : records) {
      if (!std::isfinite(rec["frame_mean"].get<double>())) continue;
      json k = rec["axes"];
      k.erase("mapping");
      by[k.dump()].push_back(&rec);
    }
    for (auto& [k, v] : by) {
      if (v.size() < 2) continue;
      std::sort(v.begin(), v.end(), [](const json* a, const json* b) { return (*a)["frame_mean"].get<double>() < (*b)["frame_mean"].get<double>(); });
      json g = {{"axes", json::parse(k)}, {"mappings", json::array()}};
      const double best = (*v.front())["frame_mean"].get<double>();
      for (const json* x : v)
        g["mappings"].push_back({{"mapping", (*x)["axes"]["mapping"]}, {"job", (*x)["id"]}, {"frame_mean_ms", (*x)["frame_mean"]},
                                 {"vs_best", report::regret((*x)["frame_mean"].get<double>(), best)}});
      g["best"] = (*v.front())["axes"]["mapping"];
      json val = validate_group(v, s.out);
      if (!val.is_null()) g["validation"] = val;
      for (const json* x : v)
        if ((*x)["axes"]["mapping"] == "partitioner") g["partitioner_regret"] = report::regret((*x)["frame_mean"].get<double>(), best);
      groups.push_back(g);
    }
    if (!groups.empty()) {
      std::string md = "# " + s.name + ": measured frame time per mapping\n\n"
                       "Jobs equal on every axis but the mapping, ranked by mean frame time (Σ of block and transfer times per "
                       "frame, over all measured frames). vs best = time / best time − 1.\n\n";
      for (const auto& g : groups) {
        std::string title;
        for (auto it = g["axes"].begin(); it != g["axes"].end(); ++it) {
          std::string t = text_of(it.value());
          if (!t.empty() && t != "false") title += (title.empty() ? "" : ", ") + it.key() + " " + t;
        }
        const json val = g.value("validation", json());
        md += "## " + title + "\n\n| rank | mapping | frame ms | vs best | predicted ms | error % | job |\n|---:|---|---:|---:|---:|---:|---|\n";
        int rank = 0;
        for (const auto& m : g["mappings"]) {
          std::string pred = "", err = "";
          if (val.is_object() && val.contains("jobs") && val["jobs"].contains(m["job"].get<std::string>())) {
            const json& pj = val["jobs"][m["job"].get<std::string>()];
            if (pj.contains("predicted_ms")) pred = fmt::format("{:.4f}", pj["predicted_ms"].get<double>());
            if (pj.contains("error_pct") && pj["error_pct"].is_number())
              err = fmt::format("{:+.1f}{}", pj["error_pct"].get<double>(), pj.value("in_sample", false) ? " (in sample)" : "");
          }
          md += fmt::format("| {} | `{}` | {:.4f} | {:+.1f} % | {} | {} | `{}` |\n", ++rank, m["mapping"].get<std::string>(), m["frame_mean_ms"].get<double>(),
                            m["vs_best"].get<double>() * 100, pred, err, m["job"].get<std::string>());
        }
        if (val.is_object() && val.contains("metrics")) {
          auto f = [](const json& x) { return x.is_number() ? fmt::format("{:.3f}", x.get<double>()) : std::string("n/a"); };
          for (const char* k : {"all", "out_of_sample"}) {
            const json& mm = val["metrics"][k];
            md += fmt::format("\n{}: n {}, MAPE {} %, Spearman {}, Kendall tau-b {}.", std::string(k) == "all" ? "All mappings" : "Out of sample",
                              mm.value("n", 0), f(mm["mape_pct"]), f(mm["spearman"]), f(mm["kendall_tau_b"]));
          }
          md += " The model was fitted on the single-kind jobs (in sample), as `adequa validate` does.\n";
          if (val.contains("partitioner") && val["partitioner"].contains("job")) {
            const json& pp = val["partitioner"];
            md += pp["job"].is_null() ? "The partitioner's choice (" + pp.value("solver", "") + ") is not among the sweep's mappings.\n"
                                      : fmt::format("The partitioner's choice ({}, job `{}`): predicted {:.4f} ms, regret {}.\n", pp.value("solver", ""),
                                                    pp["job"].get<std::string>(), pp["predicted_ms"].get<double>(),
                                                    pp["regret"].is_number() ? fmt::format("{:.2f} %", pp["regret"].get<double>() * 100) : "n/a");
          }
        } else if (val.is_object() && val.contains("error")) {
          md += "\nNo prediction: " + val["error"].get<std::string>() + "\n";
        }
        if (g.contains("partitioner_regret")) md += fmt::format("\nThe partitioner's regret: {:.2f} %.\n", g["partitioner_regret"].get<double>() * 100);
        md += "\n";
      }
      write_file_atomic(dir / "mappings.md", md);
    }
  }

  // Plots: per axis with more than one value, the mean frame time per value, one series per algorithm.
  json figures = json::array(), skipped_figures = json::object();
  if (o.plots) {
    for (const char* axis : {"preset", "extractor", "dataset", "mapping", "platform", "algorithm"}) {
      std::map<std::string, std::map<std::string, std::vector<double>>> series;  // algorithm -> value -> frame means
      std::set<std::string> values;
      for (const auto& rec : records) {
        double fm = rec["frame_mean"].get<double>();
        if (!std::isfinite(fm)) continue;
        std::string val = text_of(rec["axes"].value(axis, json()));
        values.insert(val);
        series[std::string(axis) == "algorithm" ? "all" : rec["axes"].value("algorithm", "")][val].push_back(fm);
      }
      if (values.size() < 2) continue;
      if (values.size() > 40) {  // a bar per value stops being readable (and matplotlib takes minutes on 10 000)
        skipped_figures[axis] = fmt::format("{} values: too many for a bar chart (the data is in results.csv)", values.size());
        continue;
      }
      json data = {{"axis", axis}, {"title", fmt::format("{}: mean frame time by {}", s.name, axis)}, {"series", series}};
      ensure_writable_dir(dir / "figures");
      fs::path png = dir / "figures" / fmt::format("by-{}.png", axis);
      write_file_atomic(dir / "figures" / fmt::format("by-{}.json", axis), dump_pretty(data));
      if (run_plot("sweep", data, png)) figures.push_back(png.string());
    }
  }

  json summary = {{"format", "adequa.sweep-collect/1"}, {"sweep", s.name}, {"file", s.file.string()}, {"out", s.out.string()},
                  {"jobs", s.jobs.size()}, {"complete", r.complete}, {"failed", failed}, {"missing", missing}, {"rows", r.rows},
                  {"results", {(dir / "results.csv").string(), (dir / "results.json").string()}}, {"mappings", groups},
                  {"figures", figures}, {"figures_skipped", skipped_figures}};
  write_file_atomic(dir / "collect.json", dump_pretty(summary));
  r.summary = summary;
  return r;
}

}  // namespace adequa::sweep
