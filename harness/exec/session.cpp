#include "harness/exec/session.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <map>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "harness/exec/recorders.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/machine.hpp"
#include "harness/util/outdir.hpp"

namespace adequa {
namespace fs = std::filesystem;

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

namespace {

// What marks a folder as a run's results (besides the lock file): it may be replaced.
constexpr std::initializer_list<const char*> kRunMarkers = {"manifest.json", "summary.json", "records.csv", "runs", "status.json"};

std::string str_of(const json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

std::string run_dir_name(int run) { return fmt::format("run-{:04d}", run); }

// "run-NNNN" -> NNNN, else -1.
int parse_run_dir(const std::string& name) {
  if (name.size() < 5 || name.size() > 13 || name.rfind("run-", 0) != 0) return -1;
  for (std::size_t i = 4; i < name.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return -1;
  return std::stoi(name.substr(4));
}

void fsync_dir(const fs::path& d) {
  int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

struct Committed {
  int run;
  fs::path dir;
  json info;
};

// The committed runs of out: runs/run-0000 .. run-(k-1), each whole (run.json says complete,
// records.csv there). Anything else under runs/ — a run after a gap, a temporary folder a kill
// left — is removed (the caller holds the folder's lock).
std::vector<Committed> scan_committed(const fs::path& out) {
  std::vector<Committed> c;
  const fs::path runs = out / "runs";
  std::error_code ec;
  if (!fs::is_directory(runs, ec)) return c;
  std::set<int> present;
  std::vector<fs::path> others;
  for (const auto& e : fs::directory_iterator(runs, ec)) {
    int k = parse_run_dir(e.path().filename().string());
    if (k >= 0 && e.is_directory()) present.insert(k);
    else others.push_back(e.path());
  }
  int k = 0;
  while (present.count(k)) {
    const fs::path d = runs / run_dir_name(k);
    json info;
    try {
      info = load_json_file(d / "run.json");
    } catch (const std::exception&) {
      break;
    }
    if (!fs::is_regular_file(d / "records.csv", ec) || info.value("status", "") != "complete" || info.value("run", -1) != k) break;
    c.push_back({k, d, info});
    ++k;
  }
  for (int r : present)
    if (r >= k) fs::remove_all(runs / run_dir_name(r), ec);
  for (const auto& p : others) fs::remove_all(p, ec);
  return c;
}

// What a killed command left half written: NAME.tmp.PID files (write_file_atomic) and
// .runs.old.PID (the runs of a replaced session, being removed).
void remove_temporaries(const fs::path& out) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(out, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(".runs.old.", 0) == 0) {
      stale.push_back(e.path());
      continue;
    }
    auto p = n.rfind(".tmp.");
    if (p == std::string::npos || p + 5 >= n.size()) continue;
    bool digits = true;
    for (std::size_t i = p + 5; i < n.size(); ++i) digits &= bool(std::isdigit(static_cast<unsigned char>(n[i])));
    if (digits && e.is_regular_file(ec)) stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove_all(p, ec);
}

// One complete run, committed as a unit: written into runs/.run-NNNN.tmp.PID/ and renamed to
// runs/run-NNNN/ (the rename is the commit).
void commit_run(const fs::path& out, int run, const std::string& rows, const std::string* trace, const json& info) {
  const fs::path runs = out / "runs";
  std::error_code ec;
  fs::create_directories(runs, ec);
  if (ec) throw InputError(runs.string(), "cannot create directory (" + ec.message() + ")", "a writable results folder");
  const fs::path tmp = runs / fmt::format(".{}.tmp.{}", run_dir_name(run), ::getpid());
  const fs::path dst = runs / run_dir_name(run);
  fs::remove_all(tmp, ec);
  fs::create_directory(tmp);
  write_file_atomic(tmp / "records.csv", std::string(CsvRecorder::header()) + rows);
  if (trace) write_file_atomic(tmp / "trace.json", *trace);
  write_file_atomic(tmp / "run.json", dump_pretty(info));
  fsync_dir(tmp);
  fs::remove_all(dst, ec);
  fs::rename(tmp, dst);
  fsync_dir(runs);
}

std::string shown(const json* e) {
  if (!e) return "none";
  if (e->contains("hash")) return "hash " + (*e)["hash"].get<std::string>();
  const json& v = (*e)["value"];
  if (v.is_null()) return "unknown";
  return v.is_string() ? v.get<std::string>() : v.dump();
}

}  // namespace

json session_fingerprint(const Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& o,
                         const ExecOptions& eo) {
  json f = json::object();
  auto hashed = [&](const char* key, const char* label, const std::string& source, const std::string& hash) {
    json e = {{"label", label}, {"hash", hash}};
    if (!source.empty()) e["source"] = source;
    f[key] = e;
  };
  auto valued = [&](const char* key, const char* label, const json& v) { f[key] = {{"label", label}, {"value", v}}; };
  hashed("graph", "the graph", str_of(o.inputs, "graph"), content_hash(algo.graph().to_json().dump()));
  std::string platform_source = str_of(o.inputs, "platform");
  hashed("platform", "the platform", platform_source.empty() ? "this machine's default platform" : platform_source,
         content_hash(platform.to_json().dump()));
  json mj = {{"assignment", mapping.assignment}};
  if (!mapping.split.empty()) mj["split"] = mapping.split;
  std::string mapping_source = str_of(o.inputs, "mapping");
  hashed("mapping", "the mapping", mapping_source.empty() ? "--mode " + o.mode : mapping_source, content_hash(mj.dump()));
  std::string alg = str_of(o.inputs, "algorithm");
  valued("algorithm", "the algorithm", alg.empty() ? "a graph file (synthetic workload)" : alg);
  if (std::string p = str_of(o.inputs, "preset"); !p.empty()) {
    std::error_code ec;
    hashed("preset", "the preset", p, fs::is_regular_file(p, ec) ? file_hash(p) : content_hash("preset name: " + p));
  }
  if (std::string d = str_of(o.inputs, "dataset"); !d.empty()) hashed("dataset", "the dataset", d, folder_manifest_hash(d));
  hashed("options", "the algorithm options", o.options.empty() ? std::string() : o.options.dump(), content_hash(o.options.dump()));
  valued("runs", "--runs", eo.runs);
  valued("frames", "--frames", eo.frames);
  valued("warmup", "--warmup", eo.warmup);
  valued("model", "--model", eo.model);
  if (eo.model == "async") valued("depth", "--depth", eo.depth);
  std::string commit = source_commit();
  valued("build", "the source commit", commit.empty() ? json() : json(commit));
  return f;
}

std::vector<InputDifference> fingerprint_differences(const json& recorded, const json& now, const std::string& where) {
  std::set<std::string> keys;
  for (const json* j : {&recorded, &now})
    if (j->is_object())
      for (auto it = j->begin(); it != j->end(); ++it) keys.insert(it.key());
  std::vector<InputDifference> d;
  for (const auto& k : keys) {
    const json* a = recorded.is_object() && recorded.contains(k) ? &recorded[k] : nullptr;
    const json* b = now.is_object() && now.contains(k) ? &now[k] : nullptr;
    bool same = a && b &&
                ((a->contains("hash") && b->contains("hash") && (*a)["hash"] == (*b)["hash"]) ||
                 (a->contains("value") && b->contains("value") && (*a)["value"] == (*b)["value"]));
    if (same) continue;
    const json& e = b ? *b : *a;
    std::string source = e.contains("source") && e["source"].is_string() ? e["source"].get<std::string>() + ": " : std::string();
    d.push_back({k, e.value("label", k), "(" + source + shown(b) + " now, " + shown(a) + " in " + where + ")"});
  }
  return d;
}

std::string resume_refusal(const std::vector<InputDifference>& diffs) {
  std::string what, details;
  for (std::size_t i = 0; i < diffs.size(); ++i) {
    what += (i == 0 ? "" : i + 1 == diffs.size() ? " and " : ", ") + diffs[i].label;
    details += (i ? "; " : "") + diffs[i].label + " " + diffs[i].detail;
  }
  if (diffs.size() == 1) details = diffs[0].detail;
  return "--resume: " + what + (diffs.size() == 1 ? " differs" : " differ") + " from the run being resumed" + (diffs.size() == 1 ? " " : ": ") + details +
         "; --force-resume accepts the difference";
}

json recorded_fingerprint(const fs::path& dir, std::string* where) {
  for (const char* name : {"manifest.json", "summary.json"}) {
    const fs::path p = dir / name;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) continue;
    json j = load_json_file(p);
    if (j.is_object() && j.contains("fingerprint") && j["fingerprint"].is_object()) {
      if (where) *where = p.string();
      return j["fingerprint"];
    }
  }
  return json();
}

json run_session(Algorithm& algo, const Platform& platform, const Mapping& mapping, const SessionOptions& o) {
  // Everything that can be refused is checked before anything is written.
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
  const bool resume = o.resume || o.force_resume;
  const json fp = session_fingerprint(algo, platform, mapping, o, eo);
  const std::string fp_hash = content_hash(fp.dump());
  const fs::path target = check_output_folder(o.out);
  std::error_code ec;
  if (resume && !fs::exists(target, ec))
    throw InputError((o.out / "manifest.json").string(), "no such file", "the results folder of an earlier run to resume");
  if (!resume && !o.force && !may_replace_folder(target, kRunMarkers))
    throw InputError("--out " + o.out.string(), "a non-empty folder that holds no Adequa results",
                     "a new or empty folder, or the results of an earlier run to replace (--force writes into any folder)");
  FolderLock lock(target);
  const fs::path out = lock.dir();
  remove_temporaries(out);

  std::vector<Committed> committed;
  json forced = json::array();
  if (resume) {
    std::string where;
    json prev = recorded_fingerprint(out, &where);
    if (prev.is_null()) {
      if (fs::exists(out / "summary.json", ec) || fs::exists(out / "records.csv", ec))
        throw InputError((out / "summary.json").string(), "a results folder without input hashes (written by an older adequa)",
                         "a folder this adequa wrote: run again without --resume");
      // A folder whose command was killed before its first run: nothing to resume yet.
      std::fprintf(stderr, "adequa: --resume: %s holds no run yet: starting from run 0\n", out.c_str());
    } else {
      committed = scan_committed(out);
      try {
        json m = load_json_file(out / "manifest.json");
        if (m.contains("forced_resume") && m["forced_resume"].is_array()) forced = m["forced_resume"];
      } catch (const std::exception&) {
      }
      auto diffs = fingerprint_differences(prev, fp, where);
      if (!diffs.empty()) {
        if (!o.force_resume) throw InputError(resume_refusal(diffs));
        std::string names;
        for (const auto& d : diffs) {
          if (std::find(forced.begin(), forced.end(), json(d.key)) == forced.end()) forced.push_back(d.key);
          names += (names.empty() ? "" : ", ") + d.label;
        }
        std::fprintf(stderr, "adequa: --force-resume: accepting the difference of %s from the %zu runs kept (recorded as forced_resume)\n",
                     names.c_str(), committed.size());
      }
    }
    fs::remove(out / "records.partial.csv", ec);
  } else {
    // A new session: what an earlier one left here goes — the derived files first, then the runs
    // (moved aside in one rename, so that a kill never leaves some of them), then the manifest.
    for (const char* name : {"summary.json", "records.csv", "records.partial.csv", "trace.json", "profile.json"}) fs::remove(out / name, ec);
    if (fs::exists(out / "runs", ec)) {
      const fs::path old = out / fmt::format(".runs.old.{}", ::getpid());
      fs::remove_all(old, ec);
      fs::rename(out / "runs", old, ec);
      fs::remove_all(ec ? out / "runs" : old, ec);
    }
    fs::remove(out / "manifest.json", ec);
  }
  json manifest = {{"format", "adequa.run-manifest/1"}, {"name", o.name}, {"mode", o.mode}, {"fingerprint", fp}, {"created", utc_now()}};
  if (!forced.empty()) manifest["forced_resume"] = forced;
  write_file_atomic(out / "manifest.json", dump_pretty(manifest));
  write_file_atomic(out / "graph.json", dump_pretty(g.to_json()));
  write_file_atomic(out / "mapping.json", dump_pretty(mapping.to_json()));
  write_file_atomic(out / "platform.json", dump_pretty(platform.to_json()));

  CsvRecorder csv(out, false);
  StatsRecorder stats;
  TraceRecorder trace;
  ex.add_observer(&csv);
  ex.add_observer(&stats);
  if (o.trace) ex.add_observer(&trace);
  for (Observer* x : o.extra) ex.add_observer(x);

  // The committed runs, replayed into the recorders.
  json runs_list = json::array();
  {
    std::map<std::string, std::string> groups, kinds;
    for (const auto& b : g.blocks) groups[b.id] = b.group;
    for (const auto& u : platform.units) kinds[u.id] = u.kind;
    std::string rows_all;
    for (const auto& c : committed) {
      std::string rows = read_text_file(c.dir / "records.csv");
      auto nl = rows.find('\n');
      rows_all += nl == std::string::npos ? std::string() : rows.substr(nl + 1);
      if (o.trace && fs::exists(c.dir / "trace.json", ec)) trace.load_previous(c.dir / "trace.json");
      runs_list.push_back({{"run", c.run}, {"status", "complete"}, {"frames_done", c.info.value("frames_done", std::int64_t(0))},
                           {"frames_planned", c.info.value("frames_planned", std::int64_t(0))}});
    }
    if (!rows_all.empty()) {
      csv.set_previous_rows(rows_all);
      stats.replay_records(rows_all, groups, kinds);
    }
  }
  eo.first_run = std::min(int(committed.size()), eo.runs);

  // The context that decides whether two results compare (issue 17): CPU, governor, load at the
  // start (and, in the final summary, at the end), compiler, commit.
  json machine = machine_context();
  machine["hardware_threads"] = std::thread::hardware_concurrency();
  const std::string created = utc_now();
  auto t0 = std::chrono::steady_clock::now();
  // summary.json from the committed runs (and the partial one); `final` adds the algorithm's counts.
  auto make_summary = [&](const json& runs, bool interrupted, bool final) {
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
    s["mapping"] = mapping.to_json();  // what ran (issue 23 item 4): the executor refuses splits it cannot run
    s["runs"] = runs;
    int complete = 0;
    for (const auto& r : runs) complete += r.value("status", "") == "complete";
    if (resume) s["resumed_from_run"] = eo.first_run;
    if (!forced.empty()) s["forced_resume"] = forced;
    s["runs_complete"] = complete;
    s["interrupted"] = interrupted;
    if (!final) s["in_progress"] = true;  // written after a committed run; the session went on
    s["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    s["machine"] = machine;
    if (final) s["machine"]["load_average_end"] = load_average();
    s["created"] = created;
    s["inputs"] = o.inputs;
    s["fingerprint"] = fp;
    s["stats"] = stats.to_json();
    s["units"] = json::object();
    for (const auto& u : ex.units()) {
      json d = u->describe();
      d["kind"] = u->kind();
      d["memory"] = u->spec().memory;
      s["units"][u->id()] = d;
    }
    if (final) {
      json algo_summary = algo.summary();
      // The algorithm's counts describe its last run; where one shares a name with a session key (both
      // algorithms count "frames"), the session's protocol value stays, since --resume and the report
      // read it, and the algorithm's goes under "last_run_<key>".
      for (auto it = algo_summary.begin(); it != algo_summary.end(); ++it)
        s[s.contains(it.key()) ? "last_run_" + it.key() : it.key()] = it.value();
    }
    if (trace.dropped()) s["trace_events_dropped"] = trace.dropped();
    return s;
  };
  auto write_derived = [&](const json& s) {
    write_file_atomic(out / "records.csv", std::string(CsvRecorder::header()) + csv.complete_rows());
    write_file_atomic(out / "summary.json", dump_pretty(s));
  };
  if (!committed.empty()) write_derived(make_summary(runs_list, true, false));

  json partial;
  ex.before_run = [&](int run) { algo.begin_run(run); };
  ex.after_run = [&](const RunInfo& info) {
    algo.end_run(info.run, out, info.complete);
    json entry = {{"run", info.run}, {"status", info.complete ? "complete" : "partial"}, {"frames_done", info.frames_done},
                  {"frames_planned", info.frames_planned}};
    if (!info.complete) {
      partial = entry;
      return;
    }
    json record = entry;
    record["format"] = "adequa.run-record/1";
    record["fingerprint_hash"] = fp_hash;
    record["created"] = utc_now();
    std::string tr = o.trace ? trace.run_trace() : std::string();
    commit_run(out, info.run, csv.last_run_rows(), o.trace ? &tr : nullptr, record);
    runs_list.push_back(entry);
    write_derived(make_summary(runs_list, true, false));
  };

  ExecOutcome outcome = ex.execute(eo);

  json all_runs = runs_list;
  if (!partial.is_null()) all_runs.push_back(partial);
  json s = make_summary(all_runs, outcome.interrupted, true);
  int complete = s["runs_complete"];
  json prof = stats.profile_json();
  prof["meta"] = {{"source", "adequa run"}, {"name", o.name}, {"mode", o.mode}, {"model", eo.model}, {"runs", complete},
                  {"frames", eo.frames}, {"machine", s["machine"]}, {"created", s["created"]}};
  write_file_atomic(out / "profile.json", dump_pretty(prof));
  if (o.trace) trace.write(out / "trace.json");
  write_derived(s);
  if (outcome.interrupted) throw Interrupted();
  return s;
}

}  // namespace adequa
