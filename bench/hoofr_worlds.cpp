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
#include "harness/util/json.hpp"

int main(int argc, char** argv) {
  using namespace adequa;
  CLI::App app{"HOOFR-SLAM accuracy over rendered worlds"};
  std::string out, data, extractor = "hoofr", only, kind = "cpu_pool";
  bool quick = false, check = false, frames_csv = false, list = false, resume = false;
  int threads = 2;
  std::string range;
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
  app.add_flag("--resume", resume, "Keep the worlds OUT/worlds/ already holds for the same world and extractor; run the others");
  app.add_option("--range", range, "Only the worlds A..B-1 of the list (A:B, indices as --list prints them)");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<hoofr::WorldSpec> all = hoofr::benchmark_worlds(quick);
    std::size_t lo = 0, hi = all.size();
    if (!range.empty()) {
      const auto colon = range.find(':');
      try {
        if (colon == std::string::npos) throw std::invalid_argument(range);
        lo = std::stoul(range.substr(0, colon));
        hi = std::stoul(range.substr(colon + 1));
      } catch (const std::exception&) {
        throw InputError("--range", range, "A:B with 0 <= A < B");
      }
      if (lo >= hi || hi > all.size()) throw InputError("--range", range, fmt::format("A:B with 0 <= A < B <= {}", all.size()));
    }
    std::vector<hoofr::WorldSpec> worlds;
    for (std::size_t i = lo; i < hi; ++i)
      if (only.empty() || all[i].name.find(only) != std::string::npos) worlds.push_back(all[i]);
    if (list) {
      for (std::size_t i = 0; i < all.size(); ++i) fmt::print("{:2} {}\n", i, all[i].name);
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
    // Each world's result is its own file, written when the world ends (an interrupted benchmark
    // keeps the worlds it finished); the table is made from every result file of the list.
    const std::filesystem::path per_world = std::filesystem::path(out) / "worlds";
    std::filesystem::create_directories(per_world);
    auto result_path = [&](const hoofr::WorldSpec& w) { return per_world / (w.name + "-" + extractor + ".json"); };
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < worlds.size(); ++i) {
      const std::filesystem::path rp = result_path(worlds[i]);
      if (resume && std::filesystem::exists(rp) && load_json_file(rp).at("world") == worlds[i].to_json()) {
        fmt::print(stderr, "[{}/{}] {}: kept ({})\n", i + 1, worlds.size(), worlds[i].name, rp.string());
        continue;
      }
      if (frames_csv) o.frames_csv = std::filesystem::path(out) / "frames" / (worlds[i].name + "-" + extractor + ".csv");
      const hoofr::WorldResult r = hoofr::run_world(worlds[i], o);
      write_file_atomic(rp, r.to_json().dump(2) + "\n");
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fmt::print(stderr, "[{}/{}] {}: t_err {:.2f} %, r_err {:.3f}, ATE {:.3f} m ({:.3f} %), loops {} ({} false), lost {}, {:.1f} ms/frame{}; "
                 "{:.0f} s elapsed, ~{:.0f} s left\n",
                 i + 1, worlds.size(), r.spec.name, r.corrected.kitti_t_err, r.corrected.kitti_r_err, r.corrected.ate_rmse,
                 r.corrected.ate_percent, r.loops, r.false_loops, r.lost, r.ms_per_frame, r.failures.empty() ? "" : " FAILED", el,
                 el / double(i + 1) * double(worlds.size() - i - 1));
    }
    std::vector<hoofr::WorldResult> rows;
    for (const hoofr::WorldSpec& w : all) {
      if (!std::filesystem::exists(result_path(w))) continue;
      const json j = load_json_file(result_path(w));
      if (j.at("world") == w.to_json()) rows.push_back(hoofr::WorldResult::from_json(j));
    }
    if (rows.size() < all.size()) fmt::print(stderr, "hoofr_worlds: the table holds {} of the list's {} worlds\n", rows.size(), all.size());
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
