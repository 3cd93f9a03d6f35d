#include "harness/exec/session.hpp"

#include <chrono>
#include <map>
#include <ctime>
#include <thread>

#include <unistd.h>

#include "harness/exec/recorders.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {

Mapping mapping_for_mode(const std::string& mode, const Algorithm& algo, const Platform& platform) {
  if (mode == "accel") {
    auto m = algo.accel_mapping(platform);
    if (!m) {
      bool has_accel = false;
      for (const auto& u : platform.units) has_accel |= u.kind != "cpu" && u.kind != "cpu_pool";
      throw InputError("--mode accel",
                       has_accel ? "an algorithm with no accelerator mapping for this platform"
                                 : "a platform with no accelerator unit (in this build only cpu and cpu_pool units)",
                       "an accelerator unit (e.g. kind opencl) that the algorithm's blocks implement");
    }
    return *m;
  }
  return mode_mapping(mode, algo.graph(), platform);
}

static std::string utc_now() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json run_session(Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& o) {
  ensure_writable_dir(o.out);
  std::int64_t avail = algo.frames_available();
  ExecOptions eo = o.exec;
  if (avail >= 0 && eo.frames + eo.warmup > avail) {
    if (avail <= eo.warmup)
      throw InputError("--frames", std::to_string(eo.frames) + " frames after " + std::to_string(eo.warmup) + " warm-up frames",
                       "at most the " + std::to_string(avail) + " frames the dataset holds");
    eo.frames = avail - eo.warmup;
  }
  const Graph& g = algo.graph();
  Executor ex(g, platform, mapping, [&](const BlockSpec& b, Unit& u) { return algo.make_block(b, u); });
  CsvRecorder csv(o.out);
  StatsRecorder stats;
  TraceRecorder trace;
  ex.add_observer(&csv);
  ex.add_observer(&stats);
  if (o.trace) ex.add_observer(&trace);
  for (Observer* x : o.extra) ex.add_observer(x);
  json previous_runs = json::array();
  if (o.resume) {
    std::filesystem::path sp = o.out / "summary.json";
    if (!std::filesystem::exists(sp))
      throw InputError(sp.string(), "no such file", "the results folder of an earlier run to resume");
    json prev = load_json_file(sp);
    JsonView pv(prev, sp.string());
    auto same = [&](const char* key, const json& now) {
      if (!prev.contains(key) || prev[key] != now)
        throw InputError(pv.where(key), prev.contains(key) ? describe(prev[key]) : "no such key", describe(now) + " as in this command");
    };
    same("name", o.name);
    same("mode", o.mode);
    same("model", eo.model);
    same("frames", eo.frames);
    same("warmup", eo.warmup);
    int done = 0;
    for (const auto& r : prev.value("runs", json::array())) {
      if (r.value("status", "") != "complete") break;
      previous_runs.push_back(r);
      ++done;
    }
    eo.first_run = std::min(done, eo.runs);
    std::map<std::string, std::string> groups, kinds;
    for (const auto& b : g.blocks) groups[b.id] = b.group;
    for (const auto& u : platform.units) kinds[u.id] = u.kind;
    std::filesystem::path rec = o.out / "records.csv";
    if (done > 0 && std::filesystem::exists(rec)) {
      std::string rows = read_text_file(rec);
      auto nl = rows.find('\n');
      rows = nl == std::string::npos ? std::string() : rows.substr(nl + 1);
      csv.set_previous_rows(rows);
      stats.replay_records(rows, groups, kinds);
    }
    if (done > 0 && o.trace && std::filesystem::exists(o.out / "trace.json")) trace.load_previous(o.out / "trace.json");
    std::error_code ec;
    std::filesystem::remove(o.out / "records.partial.csv", ec);
  }
  ex.before_run = [&](int run) { algo.begin_run(run); };
  ex.after_run = [&](const RunInfo& info) { algo.end_run(info.run, o.out, info.complete); };

  auto t0 = std::chrono::steady_clock::now();
  ExecOutcome outcome = ex.execute(eo);
  double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  json s;
  s["format"] = "adequa.run/1";
  s["name"] = o.name;
  s["mode"] = o.mode;
  s["model"] = eo.model;
  s["runs_requested"] = eo.runs;
  s["frames"] = eo.frames;
  s["warmup"] = eo.warmup;
  if (eo.model == "async") s["depth"] = eo.depth;
  s["platform"] = platform.name;
  s["assignment"] = mapping.assignment;
  s["runs"] = previous_runs;
  int complete = int(previous_runs.size());
  if (o.resume) s["resumed_from_run"] = eo.first_run;
  for (const auto& r : outcome.runs) {
    s["runs"].push_back({{"run", r.run}, {"status", r.complete ? "complete" : "partial"}, {"frames_done", r.frames_done},
                         {"frames_planned", r.frames_planned}});
    complete += r.complete ? 1 : 0;
  }
  s["runs_complete"] = complete;
  s["interrupted"] = outcome.interrupted;
  s["wall_s"] = wall_s;
  s["machine"] = {{"host", host}, {"hardware_threads", std::thread::hardware_concurrency()}};
  s["created"] = utc_now();
  s["inputs"] = o.inputs;
  s["stats"] = stats.to_json();
  s["units"] = json::object();
  for (const auto& u : ex.units()) {
    json d = u->describe();
    d["kind"] = u->kind();
    d["memory"] = u->spec().memory;
    s["units"][u->id()] = d;
  }
  json algo_summary = algo.summary();
  // The algorithm's counts describe its last run; where one shares a name with a session key (both
  // algorithms count "frames"), the session's protocol value stays, since --resume and the report
  // read it, and the algorithm's goes under "last_run_<key>".
  for (auto it = algo_summary.begin(); it != algo_summary.end(); ++it)
    s[s.contains(it.key()) ? "last_run_" + it.key() : it.key()] = it.value();
  if (trace.dropped()) s["trace_events_dropped"] = trace.dropped();

  json prof = stats.profile_json();
  prof["meta"] = {{"source", "adequa run"}, {"name", o.name}, {"mode", o.mode}, {"model", eo.model}, {"runs", complete},
                  {"frames", eo.frames}, {"machine", s["machine"]}, {"created", s["created"]}};
  write_file_atomic(o.out / "graph.json", dump_pretty(g.to_json()));
  write_file_atomic(o.out / "mapping.json", dump_pretty(mapping.to_json()));
  write_file_atomic(o.out / "platform.json", dump_pretty(platform.to_json()));
  write_file_atomic(o.out / "profile.json", dump_pretty(prof));
  if (o.trace) trace.write(o.out / "trace.json");
  write_file_atomic(o.out / "summary.json", dump_pretty(s));
  if (outcome.interrupted) throw Interrupted();
  return s;
}

}  // namespace adequa
