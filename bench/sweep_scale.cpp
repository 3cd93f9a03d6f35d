// The sweep at scale (issue 19): plan and collect time for a 10 000-job grid.
//   sweep_scale [--jobs N] [--blocks B] [--out DIR] [--check]
// A synthetic graph of B blocks (cpu or cpu_pool each) gives 2^B mappings; "all" with max N
// samples N of them, so the grid is N jobs. The plan is timed with no result on disk and again
// with every result on disk; one job is run for real and its job.json cloned into the other
// N − 1 result folders (ids, axes and specs their own), then collect is timed over them.
// --check exits 1 when plan > 2 s or collect > 10 s (the targets).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "harness/model/platform.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;
using adequa::json;
namespace sw = adequa::sweep;

namespace {
template <class F>
double seconds(F&& f) {
  auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Plan and collect time of a large sweep"};
  int jobs = 10000, blocks = 14;
  std::string out = (fs::temp_directory_path() / "adequa-sweep-scale").string();
  bool check = false;
  app.add_option("--jobs", jobs, "Jobs in the grid");
  app.add_option("--blocks", blocks, "Blocks of the synthetic graph (2^blocks mappings)");
  app.add_option("--out", out, "Work folder (replaced)");
  app.add_flag("--check", check, "Exit 1 when plan > 2 s or collect > 10 s");
  CLI11_PARSE(app, argc, argv);
  if ((1ull << blocks) < std::uint64_t(jobs)) {
    std::fprintf(stderr, "--blocks %d gives %llu mappings, fewer than %d jobs\n", blocks, 1ull << blocks, jobs);
    return 2;
  }
  const fs::path dir = out;
  fs::remove_all(dir);
  fs::create_directories(dir);
  json g = {{"format", "adequa.graph/1"}, {"blocks", json::array()}, {"edges", json::array()}};
  for (int b = 0; b < blocks; ++b) {
    g["blocks"].push_back({{"id", fmt::format("B{:02d}", b)}, {"kinds", json::array({"cpu", "cpu_pool"})}, {"params", {{"spin_us", 1}}}});
    if (b) g["edges"].push_back({{"from", fmt::format("B{:02d}", b - 1)}, {"to", fmt::format("B{:02d}", b)}, {"bytes", 256}});
  }
  adequa::write_file_atomic(dir / "g.json", adequa::dump_pretty(g));
  adequa::Platform::local_default(false).save((dir / "platform.json").string());  // cpu0 and pool0: 2^blocks mappings
  json sweep = json::object();
  sweep["format"] = "adequa.sweep/1";
  sweep["name"] = "scale";
  sweep["output"] = "out";
  sweep["algorithms"] = json::array({json::object({{"graph", "g.json"}})});
  sweep["platforms"] = json::array({"platform.json"});
  sweep["mappings"] = json::object({{"all", json::object({{"max", jobs}, {"seed", 1}})}});
  sweep["protocol"] = json::object({{"runs", 1}, {"frames", 2}, {"warmup", 0}});
  adequa::write_file_atomic(dir / "sweep.json", adequa::dump_pretty(sweep));

  sw::Sweep s;
  sw::PlanSummary p;
  double plan_empty = 1e9;
  for (int rep = 0; rep < 3; ++rep)
    plan_empty = std::min(plan_empty, seconds([&] {
      s = sw::load_sweep(dir / "sweep.json");
      p = sw::write_plan(s);
    }));
  std::printf("grid: %zu jobs (%d blocks, %llu mappings)\n", s.jobs.size(), blocks, 1ull << blocks);
  std::printf("plan, no result on disk: %.3f s (best of 3)\n", plan_empty);

  // One real result, cloned.
  if (sw::run_job(s.out, s.jobs[0], false) != 0) {
    std::fprintf(stderr, "the template job failed\n");
    return 1;
  }
  json tmpl = adequa::load_json_file(sw::job_dir(s.out, s.jobs[0].id) / "job.json");
  double fill = seconds([&] {
    for (std::size_t i = 1; i < s.jobs.size(); ++i) {
      json r = tmpl;
      r["id"] = s.jobs[i].id;
      r["index"] = s.jobs[i].index;
      r["axes"] = s.jobs[i].axes;
      r["spec"] = s.jobs[i].spec;
      fs::path jd = sw::job_dir(s.out, s.jobs[i].id);
      fs::create_directories(jd);
      std::ofstream(jd / "job.json") << r.dump(2);
    }
  });
  std::printf("wrote %zu cloned results in %.1f s (job.json of %zu bytes each)\n", s.jobs.size() - 1, fill, tmpl.dump(2).size());

  double plan_full = 1e9;
  for (int rep = 0; rep < 3; ++rep)
    plan_full = std::min(plan_full, seconds([&] {
      s = sw::load_sweep(dir / "sweep.json");
      p = sw::write_plan(s);
    }));
  std::printf("plan, every result on disk: %.3f s (best of 3; %zu complete, %zu to run)\n", plan_full, p.complete, p.pending);

  sw::CollectOptions co;
  co.plots = false;
  sw::CollectResult cr;
  double collect_s = 1e9;
  for (int rep = 0; rep < 2; ++rep)
    collect_s = std::min(collect_s, seconds([&] {
      s = sw::load_sweep(dir / "sweep.json");
      cr = sw::collect(s, co);
    }));
  std::printf("collect: %.3f s (best of 2; %zu complete, %zu rows, results.csv %.1f MB, results.json %.1f MB)\n", collect_s, cr.complete, cr.rows,
              double(fs::file_size(s.out / "collect" / "results.csv")) / 1e6, double(fs::file_size(s.out / "collect" / "results.json")) / 1e6);
  json j = {{"jobs", s.jobs.size()}, {"plan_empty_s", plan_empty}, {"plan_complete_s", plan_full}, {"collect_s", collect_s}, {"rows", cr.rows}};
  std::printf("%s\n", j.dump().c_str());
  if (check && (std::max(plan_empty, plan_full) > 2 || collect_s > 10)) {
    std::fprintf(stderr, "FAILED: plan must take at most 2 s and collect at most 10 s\n");
    return 1;
  }
  return 0;
}
