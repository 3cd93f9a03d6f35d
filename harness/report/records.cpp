#include "harness/report/records.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/stats.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

namespace {

std::vector<std::string_view> split_csv(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t p = 0;
  while (true) {
    std::size_t c = line.find(',', p);
    out.push_back(line.substr(p, c == std::string_view::npos ? std::string_view::npos : c - p));
    if (c == std::string_view::npos) break;
    p = c + 1;
  }
  return out;
}

template <class T>
T to_num(std::string_view s, const std::string& where, std::size_t line, const char* column) {
  T v{};
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size())
    throw InputError(fmt::format("{}: line {}, column {}", where, line, column), "\"" + std::string(s) + "\"", "an integer");
  return v;
}

}  // namespace

std::vector<RecordRow> parse_records(const std::string& text, const std::string& where) {
  std::vector<RecordRow> rows;
  std::size_t p = 0, line = 0;
  while (p < text.size()) {
    std::size_t e = text.find('\n', p);
    std::string_view l(text.data() + p, (e == std::string::npos ? text.size() : e) - p);
    p = e == std::string::npos ? text.size() : e + 1;
    ++line;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (line == 1) {
      if (l.rfind("run,frame,block,unit,start_ns,end_ns", 0) != 0)
        throw InputError(where + ": line 1", "\"" + std::string(l.substr(0, 60)) + "\"", "the header run,frame,block,unit,start_ns,end_ns,...");
      continue;
    }
    if (l.empty()) continue;
    auto f = split_csv(l);
    if (f.size() < 6) throw InputError(fmt::format("{}: line {}", where, line), fmt::format("{} columns", f.size()), "at least 6 columns");
    RecordRow r;
    r.run = to_num<int>(f[0], where, line, "run");
    r.frame = to_num<std::int64_t>(f[1], where, line, "frame");
    r.block = std::string(f[2]);
    r.unit = std::string(f[3]);
    r.start_ns = to_num<std::int64_t>(f[4], where, line, "start_ns");
    r.end_ns = to_num<std::int64_t>(f[5], where, line, "end_ns");
    if (r.end_ns < r.start_ns) throw InputError(fmt::format("{}: line {}", where, line), "end_ns < start_ns", "end_ns >= start_ns");
    rows.push_back(std::move(r));
  }
  return rows;
}

void write_run_status(const fs::path& dir, const std::string& status, const std::string& reason) {
  ensure_writable_dir(dir);
  json j = {{"format", "adequa.run-status/1"}, {"status", status}, {"reason", reason}};
  write_file_atomic(dir / "status.json", dump_pretty(j));
}

RunFolder read_run_folder(const fs::path& dir, const std::string& mode, const fs::path& report_root) {
  RunFolder f;
  f.dir = dir;
  f.mode = mode;
  std::error_code ec;
  fs::path rel = fs::relative(dir, report_root, ec);
  f.rel = ec || rel.empty() ? dir.string() : rel.string();
  if (fs::exists(dir / "status.json")) {
    json st = load_json_file(dir / "status.json");
    JsonView v(st, (dir / "status.json").string());
    v.require_format("adequa.run-status/1");
    f.status = v.at("status").get_string();
    f.reason = v.string_or("reason", "");
    if (f.status != "complete" && !fs::exists(dir / "summary.json")) return f;
  }
  if (!fs::exists(dir / "summary.json")) {
    if (f.status.empty()) {
      f.status = "missing";
      f.reason = "no summary.json in " + f.rel;
    }
    return f;
  }
  f.summary = load_json_file(dir / "summary.json");
  JsonView s(f.summary, (dir / "summary.json").string());
  s.require_format("adequa.run/1");
  f.runs_requested = int(s.at("runs_requested").get_int());
  f.frames = s.at("frames").get_int();
  std::set<int> complete;
  JsonView runs = s.at("runs");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    RunStatus r;
    r.run = int(runs.at(i).at("run").get_int());
    r.status = runs.at(i).at("status").get_string();
    r.frames_done = runs.at(i).int_or("frames_done", 0);
    r.frames_planned = runs.at(i).int_or("frames_planned", 0);
    if (r.status == "complete") complete.insert(r.run);
    f.runs.push_back(r);
  }
  if (fs::exists(dir / "records.csv")) {
    auto rows = parse_records(read_text_file(dir / "records.csv"), (dir / "records.csv").string());
    std::set<int> seen;
    for (auto& r : rows) {
      if (!complete.count(r.run)) continue;  // never average in a run not marked complete
      seen.insert(r.run);
      if (!r.transfer()) f.block_unit[r.block] = r.unit;
      f.rows.push_back(std::move(r));
    }
    f.complete_runs.assign(seen.begin(), seen.end());
  }
  int partial = 0;
  for (const auto& r : f.runs) partial += r.status != "complete";
  if (f.status == "failed") {
    // A failure after some complete runs: keep them, say so.
  } else if (int(f.complete_runs.size()) == f.runs_requested && partial == 0) {
    f.status = "complete";
  } else {
    f.status = "interrupted";
    f.reason = fmt::format("{} of {} runs complete{}", f.complete_runs.size(), f.runs_requested,
                           partial ? fmt::format(", {} partial (records.partial.csv, not averaged)", partial) : std::string());
  }
  return f;
}

json Cell::to_json() const {
  json j;
  j["available"] = available;
  if (!available) {
    j["why"] = why;
    return j;
  }
  j["mean_ms"] = mean;
  j["std_ms"] = std;
  j["ci95_ms"] = std::isnan(ci95) ? json(nullptr) : json(ci95);
  j["p5_ms"] = p5;
  j["p95_ms"] = p95;
  j["n_runs"] = n_runs;
  j["frames"] = frames;
  j["source"] = source;
  return j;
}

std::pair<double, double> mean_std(const std::vector<double>& xs) {
  if (xs.empty()) return {0, 0};
  double m = 0;
  for (double x : xs) m += x;
  m /= double(xs.size());
  if (xs.size() < 2) return {m, 0};
  double s = 0;
  for (double x : xs) s += (x - m) * (x - m);
  return {m, std::sqrt(s / double(xs.size() - 1))};
}

double acceleration_pct(double t_accel, double t_base) {
  if (!(t_base > 0)) return std::nan("");
  return (1.0 - t_accel / t_base) * 100.0;
}

namespace {

Cell unavailable(const RunFolder& f) {
  Cell c;
  c.why = f.status == "complete" || f.status == "interrupted" ? "no complete run recorded" : f.status + (f.reason.empty() ? "" : ": " + f.reason);
  return c;
}

// Per run, per frame, the value selected rows add up to.
Cell cell_from(const RunFolder& f, const std::vector<std::string>& blocks, bool per_frame, bool all_blocks) {
  if (!f.usable()) return unavailable(f);
  std::set<std::string> want(blocks.begin(), blocks.end());
  std::map<int, std::map<std::int64_t, double>> by_frame;  // run -> frame -> ms
  std::map<int, std::pair<double, std::int64_t>> invocations;
  std::map<int, std::set<std::int64_t>> frames;
  std::size_t used = 0;
  for (const auto& r : f.rows) {
    frames[r.run].insert(r.frame);
    if (!all_blocks && !want.count(r.block)) continue;
    ++used;
    by_frame[r.run][r.frame] += r.ms();
    invocations[r.run].first += r.ms();
    invocations[r.run].second += 1;
  }
  Cell c;
  if (!all_blocks && used == 0) {
    c.why = "no records of " + fmt::format("{}", fmt::join(blocks, "+")) + " in " + f.rel + "/records.csv";
    return c;
  }
  std::vector<double> samples;
  for (int run : f.complete_runs) {
    const auto& fr = frames[run];
    if (fr.empty()) continue;
    double v;
    if (per_frame) {
      double sum = 0;
      for (std::int64_t fi : fr) {
        auto it = by_frame[run].find(fi);
        double x = it == by_frame[run].end() ? 0.0 : it->second;  // a block not run that frame costs 0 in it
        sum += x;
        samples.push_back(x);
      }
      v = sum / double(fr.size());
    } else {
      auto [s, n] = invocations[run];
      if (n == 0) continue;
      v = s / double(n);
      for (const auto& [fi, x] : by_frame[run]) samples.push_back(x);
    }
    c.per_run.push_back(v);
    c.frames += std::int64_t(fr.size());
  }
  if (c.per_run.empty()) {
    c.why = "no frames recorded";
    return c;
  }
  c.available = true;
  std::tie(c.mean, c.std) = mean_std(c.per_run);
  c.n_runs = int(c.per_run.size());
  c.ci95 = mean_ci(c.per_run).half_width;
  SampleStats st = compute_stats(samples);
  c.p5 = st.p5;
  c.p95 = st.p95;
  c.source = {{"records", f.rel + "/records.csv"},
              {"runs", f.complete_runs},
              {"blocks", all_blocks ? json("all blocks and transfers") : json(blocks)},
              {"statistic", per_frame ? "per run: sum of the blocks' time / frames of the run; cell: mean over runs"
                                      : "per run: mean time per invocation; cell: mean over runs"},
              {"per_run_ms", c.per_run}};
  return c;
}

}  // namespace

Cell block_time_cell(const RunFolder& f, const std::vector<std::string>& blocks) { return cell_from(f, blocks, true, false); }
Cell frame_time_cell(const RunFolder& f) { return cell_from(f, {}, true, true); }
Cell block_invocation_cell(const RunFolder& f, const std::string& block) { return cell_from(f, {block}, false, false); }

}  // namespace adequa::report
