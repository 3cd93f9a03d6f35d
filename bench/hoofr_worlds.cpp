// hoofr_worlds: HOOFR-SLAM's accuracy benchmark over many rendered stereo worlds (issue 16).
//
//   build/bench/hoofr_worlds --out results/hoofr-worlds                  the full list (24+ worlds)
//   build/bench/hoofr_worlds --out DIR --quick --check                   CI: 4 worlds of 300-440 frames
//   build/bench/hoofr_worlds --out DIR --extractor orb                   the ORB column
//   build/bench/hoofr_worlds --out DIR --only block-l1-f500 --frames-csv per-frame tracking records
//
// Writes DIR/worlds-<extractor>.{md,csv,json}; --check exits 1 when a world misses a target.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "algorithms/hoofr/worlds.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

int main(int argc, char** argv) {
  using namespace adequa;
  CLI::App app{"HOOFR-SLAM accuracy over rendered worlds"};
  std::string out, data, extractor = "hoofr", only, kind = "cpu_pool";
  bool quick = false, check = false, frames_csv = false, list = false;
  int threads = 2;
  app.add_option("--out", out, "Output folder for the tables");
  app.add_option("--data", data, "Where worlds are rendered and kept (default: temporary, removed after each run)");
  app.add_option("--extractor", extractor, "hoofr or orb")->check(CLI::IsMember({"hoofr", "orb"}));
  app.add_option("--only", only, "Run only the worlds whose name contains this text");
  app.add_option("--kind", kind, "Unit kind of every block: cpu or cpu_pool")->check(CLI::IsMember({"cpu", "cpu_pool"}));
  app.add_option("--threads", threads, "Threads of the cpu_pool unit")->check(CLI::Range(1, 64));
  app.add_flag("--quick", quick, "The reduced list (4 worlds of 300-440 frames, both routes)");
  app.add_flag("--check", check, "Exit 1 when any world misses a target");
  app.add_flag("--frames-csv", frames_csv, "Write each world's per-frame tracking record to OUT/frames/<world>.csv");
  app.add_flag("--list", list, "Print the worlds and exit");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<hoofr::WorldSpec> worlds;
    for (const hoofr::WorldSpec& w : hoofr::benchmark_worlds(quick))
      if (only.empty() || w.name.find(only) != std::string::npos) worlds.push_back(w);
    if (list) {
      for (const auto& w : worlds) fmt::print("{}\n", w.name);
      return 0;
    }
    if (out.empty()) throw InputError("--out", "nothing", "an output folder");
    if (worlds.empty()) throw InputError("--only", only, "text contained in a world's name (see --list)");
    std::filesystem::create_directories(out);
    hoofr::WorldRunOptions o;
    o.hoofr.extractor = extractor;
    o.kind = kind;
    o.threads = threads;
    if (!data.empty()) o.data = data;
    std::vector<hoofr::WorldResult> rows;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < worlds.size(); ++i) {
      if (frames_csv) o.frames_csv = std::filesystem::path(out) / "frames" / (worlds[i].name + "-" + extractor + ".csv");
      const hoofr::WorldResult r = hoofr::run_world(worlds[i], o);
      rows.push_back(r);
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fmt::print(stderr, "[{}/{}] {}: t_err {:.2f} %, r_err {:.3f}, ATE {:.3f} m ({:.3f} %), loops {} ({} false), lost {}, {:.1f} ms/frame{}; "
                 "{:.0f} s elapsed, ~{:.0f} s left\n",
                 i + 1, worlds.size(), r.spec.name, r.corrected.kitti_t_err, r.corrected.kitti_r_err, r.corrected.ate_rmse,
                 r.corrected.ate_percent, r.loops, r.false_loops, r.lost, r.ms_per_frame, r.failures.empty() ? "" : " FAILED", el,
                 el / double(i + 1) * double(worlds.size() - i - 1));
    }
    const std::filesystem::path base = std::filesystem::path(out) / ("worlds-" + extractor);
    write_file_atomic(base.string() + ".md", hoofr::worlds_markdown(rows, extractor));
    write_file_atomic(base.string() + ".csv", hoofr::worlds_csv(rows, extractor));
    write_file_atomic(base.string() + ".json", hoofr::worlds_json(rows, extractor).dump(2) + "\n");
    std::cout << hoofr::worlds_markdown(rows, extractor);
    int failed = 0;
    for (const auto& r : rows) failed += !r.failures.empty();
    if (check && failed > 0) {
      fmt::print(stderr, "hoofr_worlds: {} of {} worlds miss a target\n", failed, rows.size());
      return 1;
    }
    return 0;
  } catch (const InputError& e) {
    fmt::print(stderr, "hoofr_worlds: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "hoofr_worlds: internal error: {}\n", e.what());
    return 1;
  }
}
