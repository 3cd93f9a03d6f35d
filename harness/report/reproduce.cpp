// The reproduce pipeline: datasets, callgrind profiles, one session per mapping, the
// partitioner's mapping, then the report (report.cpp). Every step writes into its own folder of
// out/<study>/ and is kept when complete, so --resume only redoes what is missing or partial.
#include "harness/report/reproduce.hpp"
#include "harness/report/validate.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "harness/data/synth/generate.hpp"
#include "harness/exec/algorithm.hpp"
#include "harness/exec/session.hpp"
#include "harness/report/callgrind_profile.hpp"
#include "harness/report/cpu_load.hpp"
#include "harness/report/eta.hpp"
#include "harness/report/internal.hpp"
#include "harness/report/reproduce_log.hpp"
#include "harness/units/calibrate.hpp"
#include "harness/util/machine.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/outdir.hpp"
#include "harness/util/plot.hpp"
#include "harness/util/signal.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif
#include "partitioner/solve/solver.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

namespace {

void say(const std::string& s) { std::fprintf(stderr, "[reproduce] %s\n", s.c_str()); }

std::int64_t now_ns(clockid_t c) {
  timespec ts{};
  ::clock_gettime(c, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Process CPU time against wall time at the end of every frame: the CPU load of Figs. 8–9
// (all cores together: 100 % = every hardware thread busy). One file per run, written when the
// run ends, so a partial run's file says so in its name.
class CpuLoadSampler final : public Observer {
 public:
  explicit CpuLoadSampler(fs::path dir) : dir_(std::move(dir)) {}
  void on_run_begin(int) override { rows_ = "frame,wall_ns,process_cpu_ns\n"; }
  void on_frame_end(int, std::int64_t frame) override {
    rows_ += fmt::format("{},{},{}\n", frame, now_ns(CLOCK_MONOTONIC), now_ns(CLOCK_PROCESS_CPUTIME_ID));
  }
  void on_run_end(const RunInfo& info) override {
    ensure_writable_dir(dir_);
    write_file_atomic(dir_ / fmt::format("run-{}{}.csv", info.run, info.complete ? "" : ".partial"), rows_);
  }

 private:
  fs::path dir_;
  std::string rows_;
};

const fs::path kRaplRoot = "/sys/class/powercap";

// Σ of the package energy counters (µJ) and their wrap ranges, when readable.
std::optional<std::pair<double, double>> rapl_read() {
  std::error_code ec;
  if (!fs::exists(kRaplRoot, ec)) return std::nullopt;
  double e = 0, range = 0;
  int n = 0;
  for (const auto& d : fs::directory_iterator(kRaplRoot, ec)) {
    std::string name = d.path().filename().string();
    if (name.rfind("intel-rapl:", 0) != 0 || name.find(':', 11) != std::string::npos) continue;  // packages only
    std::ifstream f(d.path() / "energy_uj"), r(d.path() / "max_energy_range_uj");
    double v = 0, m = 0;
    if (!(f >> v)) return std::nullopt;
    r >> m;
    e += v;
    range += m;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return std::make_pair(e, range);
}

// The session options of one mapping step (its fingerprint, session_fingerprint, is what
// --resume compares).
SessionOptions step_session_options(const Study& st, const std::string& mode, const fs::path& dir, const ExecOptions& eo, bool resume,
                                    const json& inputs) {
  SessionOptions so;
  so.exec = eo;
  so.exec.progress = false;
  so.exec.label = st.id + " " + mode;
  so.name = st.algorithm;
  so.mode = mode;
  so.trace = true;
  so.resume = resume;
  so.inputs = inputs;
  so.options = st.options;
  so.out = dir;
  return so;
}

// The protocol as run_session runs it (frames clamped to what the dataset holds).
ExecOptions as_run(ExecOptions eo, const Algorithm& algo) {
  std::int64_t avail = algo.frames_available();
  if (avail >= 0 && eo.frames + eo.warmup > avail && avail > eo.warmup) eo.frames = avail - eo.warmup;
  return eo;
}

// Runs before `first_run` were completed by an earlier invocation (--resume).
json run_mode_session(const Study& st, const std::string& mode, const Mapping& mapping, Algorithm& algo, const Platform& platform,
                      const fs::path& dir, const ExecOptions& eo, bool resume, const json& inputs, RunEta& eta, int first_run) {
  CpuLoadSampler sampler(dir / "cpu_load");
  // Per-core load from /proc/stat beside the records (Figs. 8–9); its thread only reads counters.
  PerCoreLoadSampler cores(dir, resume);
  // The pipeline draws its own progress line (step, run k/n, time left overall) instead of the
  // executor's bar.
  SessionProgress progress(eta, eta.find(st.id, mode), first_run, eo.runs, eo.warmup + eo.frames, eo.progress);
  SessionOptions so = step_session_options(st, mode, dir, eo, resume, inputs);
  so.extra.push_back(&sampler);
  so.extra.push_back(&cores);
  so.extra.push_back(&progress);
  auto e0 = rapl_read();
  auto t0 = std::chrono::steady_clock::now();
  auto power = [&] {
    auto e1 = rapl_read();
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (e0 && e1 && wall > 0) {
      double d = e1->first - e0->first;
      if (d < 0) d += e1->second;
      write_file_atomic(dir / "power.json", dump_pretty(json{{"format", "adequa.power/1"}, {"source", "powercap/RAPL package counters"},
                                                             {"energy_j", d * 1e-6}, {"wall_s", wall}, {"mean_w", d * 1e-6 / wall},
                                                             {"note", "whole session, all runs (warm-up frames included)"}}));
    }
  };
  try {
    json s = run_session(algo, platform, mapping, so);
    power();
    return s;
  } catch (const Interrupted&) {
    power();
    throw;
  }
}

std::string accel_unavailable_reason(const Platform& p) {
  bool has_accel = false;
  for (const auto& u : p.units) has_accel |= u.kind != "cpu" && u.kind != "cpu_pool";
  if (!has_accel) return "the platform has no accelerator unit (no OpenCL device in this build or on this machine)";
  return "the algorithm offers no CPU+accelerator mapping on this platform yet (Algorithm::accel_mapping() returned none: "
         "its accelerator blocks are not in this build)";
}

}  // namespace

Platform resolve_scenario(const std::string& scenario, const fs::path& calibrated_into, bool reuse, std::string* source) {
  if (scenario == "local") {
    fs::path checked_in = source_dir() / "scenarios" / "local.json";
    if (fs::exists(checked_in)) {
      *source = checked_in.string();
      return Platform::load(checked_in.string());
    }
    if (reuse && fs::exists(calibrated_into)) {
      *source = calibrated_into.string() + " (calibrated earlier by this reproduction)";
      return Platform::load(calibrated_into.string());
    }
    say("calibrating this machine's links (adequa calibrate)");
    CalibrationOptions co;
    co.repeats = 5;
    co.max_bytes = 16u << 20;
    Platform p = calibrate_local(co);
    ensure_writable_dir(calibrated_into.parent_path());
    p.save(calibrated_into.string());
    *source = calibrated_into.string() + " (measured now by adequa calibrate: 5 repeats, up to 16 MiB)";
    return p;
  }
  fs::path f(scenario);
  if (!fs::exists(f)) f = source_dir() / "scenarios" / (scenario + ".json");
  if (!fs::exists(f)) throw InputError("--scenario " + scenario, "no such platform file", "\"local\", a name in scenarios/ or a platform file");
  *source = f.string();
  return Platform::load(f.string());
}

ReproduceResult reproduce(const ReproduceOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  fs::path plan_file = o.plan_file.empty() ? source_dir() / "scenarios" / "reproduce.json" : o.plan_file;
  Plan plan = load_plan(plan_file, source_dir());
  for (const auto& id : o.only) plan.study(id);
  for (const auto& [id, d] : o.datasets) {
    plan.study(id);
    if (!fs::exists(d)) throw InputError("--dataset " + id + "=" + d, "no such folder", "an existing dataset folder");
  }
  std::string scen_stem = o.scenario == "local" ? "local" : fs::path(o.scenario).stem().string();
  fs::path out = o.out.empty() ? fs::path("results") / scen_stem : o.out;
  // One writer per results folder, for the whole pipeline (each mapping's folder is locked by its session too).
  FolderLock out_lock(out);
  out = fs::absolute(out_lock.dir()).lexically_normal();

  const Protocol& pr = plan.protocol;
  ExecOptions eo;
  eo.model = "sync";
  eo.runs = o.runs.value_or(o.quick ? pr.quick_runs : pr.runs);
  eo.frames = o.frames.value_or(o.quick ? pr.quick_frames : pr.frames);
  eo.warmup = o.warmup.value_or(o.quick ? pr.quick_warmup : pr.warmup);
  eo.progress = o.progress;
  eo.validate();

  std::string platform_source;
  Platform platform = resolve_scenario(o.scenario, out / "platform.json", o.resume, &platform_source);
  if (o.scenario != "local") platform.save((out / "platform.json").string());

  json context;
  context["command"] = o.command_line;
  context["scenario"] = o.scenario;
  context["platform_source"] = platform_source;
  context["plan"] = plan_file.string();
  context["quick"] = o.quick;
  context["protocol"] = {{"runs", eo.runs}, {"frames", eo.frames}, {"warmup", eo.warmup}, {"model", eo.model}};
  context["machine"] = machine_context();
  context["resume"] = o.resume;
  if (!o.only.empty()) context["only"] = o.only;
  ReproduceLog log(out, {{"command", o.command_line}, {"resume", o.resume}, {"quick", o.quick}, {"only", o.only}, {"scenario", o.scenario},
                         {"protocol", context["protocol"]}});
  context["log"] = "reproduce_log.json";
  context["invocation"] = log.index();
  json steps = json::array();
  // action: "ran" (this invocation did the work) or "reused" (kept from an earlier one).
  auto step_done = [&](const std::string& what, std::chrono::steady_clock::time_point t0, const std::string& status, const char* action,
                       json extra = json::object()) {
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    json e = {{"step", what}, {"wall_s", s}, {"status", status}, {"action", action}};
    e.update(extra);
    steps.push_back(e);
    log.step(e);
    say(fmt::format("{}: {} ({:.1f} s)", what, status, s));
  };
  // Which runs of a mapping folder this invocation ran and which it kept (from its summary.json).
  auto run_split = [&](const fs::path& dir, int first_run) {
    json ran = json::array(), kept = json::array();
    if (fs::exists(dir / "summary.json"))
      for (const auto& r : load_json_file(dir / "summary.json").value("runs", json::array())) {
        int k = r.value("run", 0);
        (k < first_run ? kept : ran).push_back(k);
      }
    return json{{"runs_run", ran}, {"runs_kept", kept}};
  };
  // The runs still to do, for the time-left estimate (a kept mapping has none).
  RunEta eta;
  for (const Study& st : plan.studies) {
    if (!o.only.empty() && std::find(o.only.begin(), o.only.end(), st.id) == o.only.end()) continue;
    for (const std::string& mode : st.modes) {
      int left = eo.runs;
      const fs::path dir = out / st.id / mode;
      if (o.resume && fs::exists(dir / "summary.json")) {
        try {
          RunFolder rf = read_run_folder(dir, mode, out);
          if (rf.runs_requested == eo.runs && (rf.status == "complete" || rf.status == "interrupted")) left = eo.runs - int(rf.complete_runs.size());
        } catch (const std::exception&) {
        }
      }
      eta.add({st.id, mode, left});
    }
  }

  bool interrupted = false;
  try {
    for (const Study& st : plan.studies) {
      if (!o.only.empty() && std::find(o.only.begin(), o.only.end(), st.id) == o.only.end()) continue;
      const fs::path sdir = out / st.id;
      ensure_writable_dir(sdir);
      // 1. The dataset: given, the plan's, or rendered.
      std::string dataset;
      if (auto it = o.datasets.find(st.id); it != o.datasets.end()) dataset = fs::absolute(it->second).string();
      else if (!st.dataset.empty()) dataset = plan.resolve(st.dataset).string();
      else if (st.synth) {
        auto t0 = std::chrono::steady_clock::now();
        synthworld::SynthOptions so;
        so.kind = synthworld::parse_rig_kind(st.synth->kind);
        so.frames = int(eo.warmup + eo.frames + st.synth->extra_frames);
        so.laps = st.synth->laps;
        so.seed = st.synth->seed;
        so.progress = o.progress;
        so.force = true;
        const fs::path data_root = o.data.empty() ? out / "data" : fs::absolute(o.data);
        fs::path ddir = data_root / st.id;
        json req = {{"kind", st.synth->kind}, {"frames", so.frames}, {"laps", so.laps}, {"seed", so.seed}};
        fs::path req_file = data_root / (st.id + ".request.json");
        bool have = fs::exists(ddir / "meta.json") && fs::exists(req_file) && load_json_file(req_file) == req;
        if (!have) {
          say(fmt::format("{}: rendering a {} dataset, {} frames ({} laps, seed {})", st.id, st.synth->kind, so.frames, so.laps, so.seed));
          so.validate();
          synthworld::generate_dataset(so, ddir);
          write_file_atomic(req_file, dump_pretty(req));
          step_done(st.id + ": dataset", t0, "rendered", "ran");
        } else {
          step_done(st.id + ": dataset", t0, "kept (rendered earlier with the same request)", "reused");
        }
        dataset = ddir.string();
      }
      AlgorithmOptions ao;
      ao.preset = st.preset;
      ao.dataset = dataset;
      ao.extra = st.options;
      json inputs = {{"algorithm", st.algorithm}, {"dataset", dataset}, {"plan", plan_file.string()}, {"scenario", o.scenario}};
      if (!st.preset.empty()) inputs["preset"] = st.preset;
      inputs["platform"] = platform_source;

      // 2. Callgrind profile (Table I).
      if (st.profile && o.profile) {
        auto t0 = std::chrono::steady_clock::now();
        ProfileRequest q;
        q.algorithm = st.algorithm;
        q.preset = st.preset;
        q.dataset = dataset;
        if (st.options.contains("extractor")) q.extractor = st.options["extractor"].get<std::string>();
        q.frames = o.quick ? st.profile_quick_frames : st.profile_frames;
        q.warmup = st.profile_warmup;
        q.out = sdir / "profile";
        q.valgrind = o.valgrind;
        q.program = o.program;
        q.resume = o.resume;
        say(fmt::format("{}: callgrind profile, {} frames", st.id, q.frames));
        try {
          ProfileResult r = profile_under_callgrind(q);
          step_done(st.id + ": profile", t0, r.reused ? "kept (complete)" : "complete", r.reused ? "reused" : "ran");
        } catch (const Interrupted&) {
          throw;
        } catch (const std::exception& e) {
          ensure_writable_dir(q.out);
          json stj = {{"format", "adequa.profile-status/1"}, {"status", "failed"}, {"note", e.what()}};
          write_file_atomic(q.out / "status.json", dump_pretty(stj));
          step_done(st.id + ": profile", t0, std::string("failed: ") + e.what(), "ran");
        }
      }

      // 3. One session per mapping; the partitioner's last, from the others' measured times.
      for (const std::string& mode : st.modes) {
        check_interrupt();
        const fs::path dir = sdir / mode;
        auto t0 = std::chrono::steady_clock::now();
        const std::size_t eta_i = eta.find(st.id, mode);
        bool resume_here = false;
        int first_run = 0;
        // The partitioner's mapping comes from the other mappings' measured times; when any of
        // them was run again since, it is solved again, and complete runs of it are kept only if
        // it still assigns every block to the same unit.
        std::optional<Mapping> partitioned;
        std::string partition_brief;
        auto solve_partitioned = [&](const Algorithm& algo) {
          MeasuredProfile mp = measured_profile(sdir, st.modes, out, false, &st);
          if (mp.used.empty()) throw std::runtime_error("no complete run of another mapping to take block times from");
          partition::BuildOptions bo;
          bo.profile_where = (sdir / "measured.profile.json").string();
          // The executor runs each block wholly on one unit (require_executable): a split mapping
          // could not be measured as predicted, so the partitioner is asked for unsplit ones.
          bo.split = false;
          mp.profile.save(bo.profile_where);
          partition::Problem p = partition::build_problem(algo.graph(), mp.profile, platform, bo);
          partition::Options po;
          po.model = partition::parse_model(st.partition_model);
          po.objective = partition::parse_objective(st.partition_objective);
          po.solver = partition::auto_solver(p, po);
          partition::Summary s = partition::solve(p, po);
          json mj = partition::mapping_json(p, s, po, {{"profile", bo.profile_where}, {"measured_from", mp.used}, {"platform", platform_source}});
          write_file_atomic(sdir / "partitioned.mapping.json", dump_pretty(mj));
          partitioned = Mapping::from_json(mj, (sdir / "partitioned.mapping.json").string());
          partition_brief = s.BriefReport();
        };
        // The step's inputs now (graph, platform, mapping, dataset, preset, options, protocol,
        // source commit), as its session would record them; null when they cannot be known yet.
        auto fingerprint_now = [&]() -> json {
          auto algo = AlgorithmRegistry::instance().get(st.algorithm).create(ao);
          Mapping m;
          if (mode == "accel") {
            auto am = algo->accel_mapping(platform);
            if (!am) return json();
            m = *am;
          } else if (mode == "partitioned") {
            if (!partitioned) solve_partitioned(*algo);
            m = *partitioned;
          } else {
            m = mapping_for_mode(mode, *algo, platform);
          }
          return session_fingerprint(*algo, platform, m, step_session_options(st, mode, dir, eo, true, inputs), as_run(eo, *algo));
        };
        json inputs_changed;
        if (o.resume && fs::exists(dir)) {
          RunFolder rf = read_run_folder(dir, mode, out);
          // A step is kept or continued only when every input is the one its runs were made with;
          // otherwise it is redone from the start (issue 23). A complete step whose only difference
          // is the source commit is kept, and the report's log says so.
          bool inputs_same = true;
          if (rf.status == "complete" || rf.status == "interrupted") {
            std::string where;
            json prev = recorded_fingerprint(dir, &where);
            try {
              json now = fingerprint_now();
              if (!now.is_null()) {
                std::vector<InputDifference> diffs;
                if (prev.is_null()) diffs.push_back({"fingerprint", "the record of its inputs", "(none: written by an older adequa)"});
                else diffs = fingerprint_differences(prev, now, where);
                bool only_build = !diffs.empty();
                for (const auto& d : diffs) only_build &= d.key == "build";
                inputs_changed = json::array();
                for (const auto& d : diffs) inputs_changed.push_back(d.key);
                if (only_build && rf.status == "complete") {
                  say(st.id + ": " + mode + ": kept, though made from another source commit " + diffs[0].detail);
                } else if (!diffs.empty()) {
                  inputs_same = false;
                  std::string r = resume_refusal(diffs);
                  r = r.substr(0, r.rfind("; --force-resume"));
                  say(st.id + ": " + mode + ": redone from the start: " + r.substr(std::string("--resume: ").size()));
                }
              }
            } catch (const Interrupted&) {
              throw;
            } catch (const std::exception& e) {
              // Complete runs are never thrown away on a check that could not be made; a resumed
              // session still refuses inputs that differ.
              say(st.id + ": " + mode + ": could not check the kept runs' inputs (" + e.what() + ")");
            }
          }
          bool same_mapping = true;
          if (inputs_same && mode == "partitioned" && rf.status == "complete") {
            try {
              if (!partitioned) solve_partitioned(*AlgorithmRegistry::instance().get(st.algorithm).create(ao));
              json now(partitioned->assignment);
              same_mapping = rf.summary.contains("assignment") && rf.summary["assignment"] == now;
              if (!same_mapping)
                say(st.id + ": partitioner: the mapping changed since the kept runs (the other mappings were run again): running it again");
            } catch (const std::exception& e) {
              // Complete runs are never thrown away on a check that could not be made.
              say(st.id + ": partitioner: could not solve again to check the kept runs (" + e.what() + "); keeping them");
            }
          }
          if (inputs_same && rf.status == "complete" && same_mapping && rf.runs_requested == eo.runs &&
              rf.summary.value("warmup", -1) == eo.warmup) {
            eta.set_runs(eta_i, 0);
            json extra = {{"runs_kept", rf.complete_runs}};
            if (inputs_changed.is_array() && !inputs_changed.empty()) extra["inputs_changed"] = inputs_changed;
            step_done(st.id + ": " + mode, t0, "kept (complete)", "reused", extra);
            continue;
          }
          resume_here = inputs_same && rf.status == "interrupted" && rf.runs_requested == eo.runs;
          // run_session continues after the leading complete runs.
          for (const auto& r : rf.runs) {
            if (r.status != "complete") break;
            ++first_run;
          }
          if (!resume_here) first_run = 0;
        }
        eta.set_runs(eta_i, eo.runs - first_run);
        if (!resume_here) {
          std::error_code ec;
          fs::remove_all(dir, ec);
        }
        ensure_writable_dir(dir);
        std::unique_ptr<Algorithm> algo;
        Mapping mapping;
        try {
          algo = AlgorithmRegistry::instance().get(st.algorithm).create(ao);
          if (mode == "accel") {
            auto m = algo->accel_mapping(platform);
            if (!m) {
              write_run_status(dir, "not available", accel_unavailable_reason(platform));
              eta.set_runs(eta_i, 0);
              step_done(st.id + ": " + mode, t0, "not available", "ran");
              continue;
            }
            mapping = *m;
          } else if (mode == "partitioned") {
            if (!partitioned) solve_partitioned(*algo);
            mapping = *partitioned;
            say(st.id + ": partitioner: " + partition_brief);
          } else {
            mapping = mapping_for_mode(mode, *algo, platform);
          }
          mapping.validate(algo->graph(), platform, st.id + " " + mode);
          say(fmt::format("{}: {} — {} runs × {} frames (+{} warm-up)", st.id, mode, eo.runs, eo.frames, eo.warmup));
          run_mode_session(st, mode, mapping, *algo, platform, dir, eo, resume_here, inputs, eta, first_run);
          std::error_code ec;
          fs::remove(dir / "status.json", ec);
          json extra = run_split(dir, first_run);
          if (!resume_here && inputs_changed.is_array() && !inputs_changed.empty()) extra["redone_because"] = inputs_changed;
          step_done(st.id + ": " + mode, t0, resume_here ? "complete (resumed)" : "complete", "ran", extra);
        } catch (const Interrupted&) {
          step_done(st.id + ": " + mode, t0, "interrupted", "ran", run_split(dir, first_run));
          throw;
        } catch (const std::exception& e) {
          // A mapping that fails is reported with its reason; the other mappings still run.
          write_run_status(dir, "failed", e.what());
          eta.set_runs(eta_i, 0);
          step_done(st.id + ": " + mode, t0, std::string("failed: ") + e.what(), "ran", run_split(dir, first_run));
        }
      }

      // 4. The out-of-sample validation of the partitioner over the study's mapping space
      // (issue 17, item 2): fitted on single-kind runs, every mapping (or an even sample)
      // predicted and measured; the report quotes its summary.
      if (st.validate && o.validate) {
        check_interrupt();
        auto t0 = std::chrono::steady_clock::now();
        const ValidateSpec& vs = *st.validate;
        ValidateOptions vo;
        vo.algorithm = st.algorithm;
        const std::string alg_name = st.algorithm;
        const AlgorithmOptions vao = ao;
        vo.make = [alg_name, vao] { return AlgorithmRegistry::instance().get(alg_name).create(vao); };
        vo.platform = platform;
        vo.platform_source = platform_source;
        vo.exec.model = eo.model;
        vo.exec.runs = o.quick ? vs.quick_runs : vs.runs;
        // Never more frames than the study's own protocol (its dataset is rendered for that).
        vo.exec.frames = std::min(o.quick ? vs.quick_frames : vs.frames, eo.frames);
        vo.exec.warmup = std::min(o.quick ? vs.quick_warmup : vs.warmup, eo.warmup);
        vo.max_mappings = o.quick ? vs.quick_max_mappings : vs.max_mappings;
        vo.out = sdir / "validate";
        vo.resume = o.resume;
        vo.progress = o.progress;
        vo.inputs = inputs;
        vo.command_line = o.command_line + "  # validate step of " + st.id;
        say(fmt::format("{}: validate — up to {} mappings, {} runs × {} frames (+{} warm-up) each", st.id, vo.max_mappings, vo.exec.runs,
                        vo.exec.frames, vo.exec.warmup));
        try {
          ensure_writable_dir(vo.out);
          std::error_code ec;
          fs::remove(vo.out / "status.json", ec);
          ValidateResult vr = validate(vo);
          const json& m = vr.summary["metrics"]["out_of_sample"];
          auto num = [](const json& x, const char* fmt_s) { return x.is_number() ? fmt::format(fmt::runtime(fmt_s), x.get<double>()) : std::string("n/a"); };
          std::string brief = fmt::format("complete: {} mappings out of sample, MAPE {}, Spearman {}, regret {}{}", m.value("n", 0),
                                          num(m.value("mape_pct", json()), "{:.1f} %"), num(m.value("spearman", json()), "{:.2f}"),
                                          vr.summary.value("regret", json()).is_number() ? fmt::format("{:.1f} %", vr.summary["regret"].get<double>() * 100) : std::string("n/a"),
                                          vr.failed ? fmt::format(", {} mappings failed", vr.failed) : std::string());
          step_done(st.id + ": validate", t0, brief, "ran");
        } catch (const Interrupted&) {
          step_done(st.id + ": validate", t0, "interrupted", "ran");
          throw;
        } catch (const std::exception& e) {
          // The report lists it as FAILED (and reproduce exits 1), as for a failed mapping.
          write_run_status(vo.out, "failed", e.what());
          step_done(st.id + ": validate", t0, std::string("failed: ") + e.what(), "ran");
        }
      }
    }
  } catch (const Interrupted&) {
    interrupted = true;
    say("interrupted: completed runs are kept; writing the report from them (run again with --resume to continue)");
  } catch (const std::exception& e) {
    log.finish("failed", e.what());
    throw;
  }
  context["steps"] = steps;
  context["machine"]["load_average_end"] = load_average();
  context["interrupted"] = interrupted;
  context["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  log.finish(interrupted ? "interrupted" : "complete");
  ReproduceResult r = write_report(plan, platform, out, context);
  r.interrupted = interrupted;
  if (interrupted) throw Interrupted();
  return r;
}

double slope(const std::vector<double>& x, const std::vector<double>& y) {
  std::size_t n = std::min(x.size(), y.size());
  if (n < 2) return std::nan("");
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= double(n);
  my /= double(n);
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < n; ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  return sxx > 0 ? sxy / sxx : std::nan("");
}

}  // namespace adequa::report
