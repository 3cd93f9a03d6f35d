// `adequa sweep collect`: every complete result in one long-format table, the missing and failed
// jobs with their logs, a validation summary per group of jobs that differ only by mapping, and
// a plot per axis (sweep.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <fmt/format.h>

#include "harness/report/validate.hpp"
#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/plot.hpp"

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
      json small = {{"id", j.id}, {"axes", j.axes}, {"frame_mean", frame_mean(rec)}};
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
        md += "## " + title + "\n\n| rank | mapping | frame ms | vs best | job |\n|---:|---|---:|---:|---|\n";
        int rank = 0;
        for (const auto& m : g["mappings"])
          md += fmt::format("| {} | `{}` | {:.4f} | {:+.1f} % | `{}` |\n", ++rank, m["mapping"].get<std::string>(), m["frame_mean_ms"].get<double>(),
                            m["vs_best"].get<double>() * 100, m["job"].get<std::string>());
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
