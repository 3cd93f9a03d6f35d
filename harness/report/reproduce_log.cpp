#include "harness/report/reproduce_log.hpp"

#include <map>
#include <time.h>

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

namespace {

double steady_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string cell(std::string s) {
  for (auto& c : s)
    if (c == '|' || c == '\n') c = c == '|' ? '/' : ' ';
  return s;
}

}  // namespace

std::string utc_timestamp() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string human_duration(double s) {
  if (!(s >= 0) || std::isinf(s)) return "?";
  long t = std::lround(s);
  if (t < 60) return fmt::format("{} s", t);
  if (t < 3600) return fmt::format("{} min {:02} s", t / 60, t % 60);
  return fmt::format("{} h {:02} min", t / 3600, (t % 3600) / 60);
}

json load_reproduce_log(const fs::path& out) {
  fs::path f = out / "reproduce_log.json";
  if (!fs::exists(f)) return {{"format", "adequa.reproduce-log/1"}, {"invocations", json::array()}};
  json j = load_json_file(f);
  JsonView v(j, f.string());
  v.require_object();
  v.require_format("adequa.reproduce-log/1");
  v.at("invocations").require_array();
  return j;
}

ReproduceLog::ReproduceLog(fs::path out, const json& invocation) : file_(out / "reproduce_log.json"), log_(load_reproduce_log(out)), t0_(steady_s()) {
  json e = invocation;
  index_ = int(log_["invocations"].size()) + 1;
  e["index"] = index_;
  e["start_utc"] = utc_timestamp();
  e["status"] = "running";
  e["steps"] = json::array();
  log_["invocations"].push_back(e);
  write();
}

void ReproduceLog::write() {
  json& e = log_["invocations"].back();
  e["wall_s"] = steady_s() - t0_;
  write_file_atomic(file_, dump_pretty(log_));
}

void ReproduceLog::step(const json& s) {
  log_["invocations"].back()["steps"].push_back(s);
  write();
}

void ReproduceLog::finish(const std::string& status, const std::string& reason) {
  json& e = log_["invocations"].back();
  e["status"] = status;
  if (!reason.empty()) e["reason"] = reason;
  e["end_utc"] = utc_timestamp();
  write();
}

std::size_t first_current_invocation(const json& log) {
  const json& inv = log["invocations"];
  std::size_t first = 0;
  for (std::size_t i = 0; i < inv.size(); ++i)
    if (!inv[i].value("resume", false) && inv[i].value("only", json::array()).empty()) first = i;
  return first;
}

ResultsTime results_time(const json& log) {
  const json& inv = log["invocations"];
  std::map<std::string, double> per_step;
  for (std::size_t i = first_current_invocation(log); i < inv.size(); ++i)
    for (const auto& s : inv[i].value("steps", json::array())) {
      if (s.value("action", "") != "ran") continue;
      const std::string step = s.value("step", std::string("?"));
      const double w = s.value("wall_s", 0.0);
      // A step that kept runs from earlier continues the earlier attempts; one that kept none
      // started again, and what ran before it no longer counts.
      if (s.contains("runs_kept") && !s["runs_kept"].empty())
        per_step[step] += w;
      else
        per_step[step] = w;
    }
  ResultsTime r;
  for (const auto& [step, w] : per_step) {
    r.total_s += w;
    r.per_study_s[step.substr(0, step.find(':'))] += w;
  }
  return r;
}

std::string log_markdown(const json& log) {
  const json& inv = log["invocations"];
  if (inv.empty()) return "";
  const std::size_t first = first_current_invocation(log);
  std::string md = "The commands that made these results, in order (`reproduce_log.json` keeps every invocation into this folder):\n\n```sh\n";
  for (std::size_t i = first; i < inv.size(); ++i) md += inv[i].value("command", std::string("adequa reproduce")) + "\n";
  md += "```\n\n| # | command | started (UTC) | ended (UTC) | wall time | status | ran | reused from earlier |\n|---:|---|---|---|---:|---|---|---|\n";
  double total = 0;
  int counted = 0;
  for (std::size_t i = 0; i < inv.size(); ++i) {
    const json& e = inv[i];
    std::vector<std::string> ran, reused;
    for (const auto& s : e.value("steps", json::array())) (s.value("action", "") == "reused" ? reused : ran).push_back(s.value("step", std::string("?")));
    std::string status = e.value("status", std::string("?"));
    if (status == "running") status = "never finished (no end recorded: killed, crashed, or still running)";
    if (e.contains("reason")) status += ": " + e["reason"].get<std::string>();
    if (i < first) status += " — superseded by #" + std::to_string(inv[first].value("index", int(first) + 1)) + " (a run without --resume redid every step)";
    double w = e.value("wall_s", 0.0);
    if (i >= first) total += w, ++counted;
    md += fmt::format("| {} | `{}` | {} | {} | {} | {} | {} | {} |\n", e.value("index", int(i) + 1), cell(e.value("command", std::string(""))),
                      e.value("start_utc", std::string("?")), e.value("end_utc", std::string("—")), human_duration(w), cell(status),
                      ran.empty() ? "—" : cell(fmt::format("{}", fmt::join(ran, ", "))), reused.empty() ? "—" : cell(fmt::format("{}", fmt::join(reused, ", "))));
  }
  md += fmt::format("\nTotal wall time of the {} invocation(s) that made these results: {} ({:.1f} s).\n\n", counted, human_duration(total), total);
  const ResultsTime rt = results_time(log);
  std::string studies;
  for (const auto& [study, w] : rt.per_study_s) studies += fmt::format("; {} {}", study, human_duration(w));
  md += fmt::format("Time the results in this folder took to make: {} ({:.1f} s{}) — each step's last run, with the earlier parts it resumed; "
                    "steps redone later, and reused ones, are not counted.\n\n",
                    human_duration(rt.total_s), rt.total_s, studies);
  md += "| # | step | status | runs run here | runs kept from earlier | wall s |\n|---:|---|---|---|---|---:|\n";
  for (std::size_t i = first; i < inv.size(); ++i)
    for (const auto& s : inv[i].value("steps", json::array())) {
      auto runs = [&](const char* k) { return s.contains(k) && !s[k].empty() ? fmt::format("{}", fmt::join(s[k].get<std::vector<int>>(), " ")) : std::string(); };
      md += fmt::format("| {} | {} | {} | {} | {} | {:.1f} |\n", inv[i].value("index", int(i) + 1), cell(s.value("step", std::string("?"))),
                        cell(s.value("status", std::string("?"))), runs("runs_run"), runs("runs_kept"), s.value("wall_s", 0.0));
    }
  return md + "\n";
}

}  // namespace adequa::report
