// adequa sweep — a study as a grid of jobs, run here or as a Slurm job array (harness/sweep/sweep.hpp).
//   adequa sweep plan FILE [--out DIR] [--json]
//   adequa sweep run FILE [-j N] [--cores C] [--out DIR] [--quiet]
//   adequa sweep task FILE (--index I [--list F] | --job ID) [--out DIR] [--no-log]
//   adequa sweep submit FILE --slurm [--partition P] [--time T] [--cpus-per-task C] [--max-parallel K] [--dry-run]
//   adequa sweep status FILE [--json]      adequa sweep cancel FILE      adequa sweep collect FILE [--no-plots] [--json]
#include <cstdio>
#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "harness/cli/command.hpp"
#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/signal.hpp"

namespace adequa::cli {
namespace {
namespace fs = std::filesystem;

struct SweepArgs {
  std::string file, out;
  bool json = false;
  std::optional<fs::path> out_opt() const { return out.empty() ? std::nullopt : std::optional<fs::path>(out); }
};

void add_common(CLI::App* c, SweepArgs& a) {
  c->add_option("file", a.file, "Sweep file (adequa.sweep/1)")->required();
  c->add_option("--out", a.out, "Output folder (instead of the file's \"output\")");
}

void register_sweep(CLI::App& app) {
  CLI::App* sw = subcommand(app, "sweep", "Grids of jobs (algorithm x dataset x mapping x platform), here or on Slurm");
  sw->require_subcommand(1);
  {
    auto a = std::make_shared<SweepArgs>();
    auto* c = sw->add_subcommand("plan", "Expand the grid into jobs; count them, estimate their time, write jobs.jsonl");
    add_common(c, *a);
    c->add_flag("--json", a->json, "Print plan.json's summary on standard output");
    c->callback([a] {
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      sweep::PlanSummary p = sweep::write_plan(s);
      if (a->json) print_json(p.to_json());
      else std::fputs(sweep::plan_text(s, p).c_str(), stdout);
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto jobs = std::make_shared<int>(1);
    auto cores = std::make_shared<int>(0);
    auto quiet = std::make_shared<bool>(false);
    auto* c = sw->add_subcommand("run", "Run the jobs without a complete result on this machine, N at a time");
    add_common(c, *a);
    c->add_option("-j,--jobs", *jobs, "Jobs at once (each still owns its cores: never more cores owned than --cores)");
    c->add_option("--cores", *cores, "Cores the jobs may own at once (default: this machine's)");
    c->add_flag("--quiet", *quiet, "No progress lines");
    c->callback([a, jobs, cores, quiet] {
      if (*jobs < 1) throw InputError("-j", std::to_string(*jobs), "at least 1");
      if (*cores < 0) throw InputError("--cores", std::to_string(*cores), "at least 1");
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      sweep::PlanSummary p = sweep::write_plan(s);
      if (!*quiet) std::fputs(sweep::plan_text(s, p).c_str(), stderr);
      sweep::LocalOptions o;
      o.parallel = *jobs;
      o.cores = *cores;
      o.sweep_file = s.file.string();
      o.quiet = *quiet;
      sweep::LocalResult r = sweep::run_local(s, p, o);
      std::printf("sweep %s: %zu done, %zu failed, %zu complete before; results in %s\n", s.name.c_str(), r.done, r.failed, r.skipped,
                  (s.out / "jobs").c_str());
      if (r.interrupted) throw Interrupted();
      if (r.failed)
        throw ResultFailure(fmt::format("{} of {} jobs failed (logs in {}; `adequa sweep status {}` lists them; run again to retry them)",
                                        r.failed, r.done + r.failed, (s.out / "logs").string(), a->file));
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto index = std::make_shared<long long>(-1);
    auto list = std::make_shared<std::string>();
    auto id = std::make_shared<std::string>();
    auto no_log = std::make_shared<bool>(false);
    auto* c = sw->add_subcommand("task", "Run one job (what a Slurm array task calls)");
    add_common(c, *a);
    c->add_option("--index", *index, "Job index: in --list when given, else in jobs.jsonl");
    c->add_option("--list", *list, "A file of job ids, one per line (slurm/submit-NNN.jobs)");
    c->add_option("--job", *id, "Job id");
    auto quiet_console = std::make_shared<bool>(false);
    c->add_flag("--no-log", *no_log, "Keep the output on this terminal (default: logs/<id>.log)");
    c->add_flag("--quiet-console", *quiet_console, "No outcome line on the terminal (sweep run prints its own)")->group("");
    c->callback([a, index, list, id, no_log, quiet_console] {
      if ((*index >= 0) == !id->empty()) throw InputError("adequa sweep task", "neither or both of --index and --job", "exactly one of them");
      // The tasks run what the plan wrote (jobs.jsonl): the sweep file only names the output folder.
      fs::path out;
      if (a->out.empty()) out = sweep::load_sweep(a->file).out;
      else out = fs::absolute(a->out).lexically_normal();
      std::vector<sweep::Job> jobs = sweep::read_jobs(out);
      std::string want = *id;
      if (*index >= 0) {
        if (!list->empty()) {
          auto ids = sweep::read_lines(*list);
          if (std::size_t(*index) >= ids.size())
            throw InputError("--index " + std::to_string(*index), fmt::format("beyond the {} jobs of {}", ids.size(), *list), "a task index of the list");
          want = ids[std::size_t(*index)];
        } else {
          if (std::size_t(*index) >= jobs.size())
            throw InputError("--index " + std::to_string(*index), fmt::format("beyond the {} jobs of the plan", jobs.size()), "an index of jobs.jsonl");
          want = jobs[std::size_t(*index)].id;
        }
      }
      const sweep::Job* job = nullptr;
      for (const auto& j : jobs)
        if (j.id == want) job = &j;
      if (!job) throw InputError("--job " + want, "no such job in " + (out / "jobs.jsonl").string(), "a job id of the plan");
      int rc = sweep::run_job(out, *job, !*no_log, *quiet_console);
      if (rc != 0) throw ResultFailure("job " + job->id + " failed (see " + (out / "failed" / (job->id + ".json")).string() + ")");
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto o = std::make_shared<sweep::SlurmOptions>();
    auto slurm = std::make_shared<bool>(false);
    auto* c = sw->add_subcommand("submit", "Submit the jobs without a complete result as a Slurm job array");
    add_common(c, *a);
    c->add_flag("--slurm", *slurm, "Submit to Slurm (sbatch); the only scheduler so far")->required();
    c->add_option("--partition", o->partition, "Slurm partition");
    c->add_option("--time", o->time, "Time limit per task (Slurm's format, e.g. 1:00:00)");
    c->add_option("--cpus-per-task", o->cpus_per_task, "Cores per task (default: the most any job owns; fewer is refused)");
    c->add_option("--max-parallel", o->max_parallel, "Tasks running at once (the array's %K)");
    c->add_flag("--dry-run", o->dry_run, "Print the script; submit nothing (the plan, jobs.jsonl, is still written)");
    c->callback([a, o] {
      if (o->cpus_per_task < 0) throw InputError("--cpus-per-task", std::to_string(o->cpus_per_task), "at least 1");
      if (o->max_parallel < 0) throw InputError("--max-parallel", std::to_string(o->max_parallel), "at least 1");
      if (!o->dry_run && !sweep::on_path(o->sbatch))
        throw InputError("adequa sweep submit --slurm", "no `sbatch` on the PATH",
                         "Slurm's client (sbatch) installed and on the PATH, or --dry-run to print the script");
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      sweep::PlanSummary p = sweep::write_plan(s);
      std::fputs(sweep::plan_text(s, p).c_str(), stderr);
      sweep::Submission sub = sweep::submit_slurm(s, p, *o);
      if (sub.tasks == 0) {
        std::printf("sweep %s: every job has a complete result; nothing to submit\n", s.name.c_str());
        return;
      }
      if (o->dry_run) {
        std::fputs(sub.script_text.c_str(), stdout);
        return;
      }
      std::printf("submitted Slurm job %s: %zu tasks (script %s)\n", sub.slurm_job_id.c_str(), sub.tasks, sub.script.c_str());
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto* c = sw->add_subcommand("status", "Jobs complete, failed and missing; the Slurm tasks (squeue/sacct when present)");
    add_common(c, *a);
    c->add_flag("--json", a->json, "Machine-readable output");
    c->callback([a] {
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      json st = sweep::status(s);
      if (a->json) print_json(st);
      else std::fputs(sweep::status_text(st).c_str(), stdout);
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto* c = sw->add_subcommand("cancel", "Cancel the sweep's Slurm jobs (scancel)");
    add_common(c, *a);
    c->callback([a] {
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      auto ids = sweep::cancel(s);
      std::printf("cancelled %zu Slurm job(s)%s\n", ids.size(), ids.empty() ? "" : (": " + fmt::format("{}", fmt::join(ids, " "))).c_str());
    });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto no_plots = std::make_shared<bool>(false);
    auto* c = sw->add_subcommand("collect", "Merge every complete result into one long table; list missing and failed jobs");
    add_common(c, *a);
    c->add_flag("--no-plots", *no_plots, "No figures");
    c->add_flag("--json", a->json, "Print collect.json on standard output");
    c->callback([a, no_plots] {
      sweep::Sweep s = sweep::load_sweep(a->file, a->out_opt());
      sweep::CollectOptions o;
      o.plots = !*no_plots;
      sweep::CollectResult r = sweep::collect(s, o);
      if (a->json) {
        print_json(r.summary);
        return;
      }
      std::printf("sweep %s: %zu of %zu jobs complete, %zu failed, %zu missing; %zu rows\n", s.name.c_str(), r.complete, s.jobs.size(),
                  r.failed, r.missing, r.rows);
      for (const auto& f : r.summary["failed"])
        std::printf("  failed  %s (%s, %s): %s\n          log: %s\n", f["id"].get<std::string>().c_str(), f["axes"].value("algorithm", "").c_str(),
                    f["axes"].value("mapping", "").c_str(), f.value("reason", "").c_str(), f.value("log", "").c_str());
      for (const auto& m : r.summary["missing"])
        std::printf("  missing %s (%s, %s)%s\n", m["id"].get<std::string>().c_str(), m["axes"].value("algorithm", "").c_str(),
                    m["axes"].value("mapping", "").c_str(), m["log"].is_string() ? (" log: " + m["log"].get<std::string>()).c_str() : "");
      std::printf("table: %s (and results.json)\n", (s.out / "collect" / "results.csv").c_str());
    });
  }
}

}  // namespace
ADEQUA_COMMANDS(register_sweep);
}  // namespace adequa::cli
