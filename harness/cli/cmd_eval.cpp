// adequa eval: accuracy of an estimate against ground truth (ATE, RPE, KITTI errors, map error,
// loop-closure precision/recall).
#include <iostream>
#include <memory>

#include "harness/cli/command.hpp"
#include "harness/eval/evaluate.hpp"
#include "harness/util/error.hpp"
#include "harness/util/plot.hpp"
#include "harness/util/outdir.hpp"

namespace adequa::cli {
namespace {

void register_eval(CLI::App& app) {
  auto* c = app.add_subcommand("eval", "Accuracy of a trajectory or topological map against ground truth");
  struct Args {
    std::string gt, est, gt_format = "auto", est_format = "auto", est_times, align = "se3", up, map, map_align = "2d-sim", loops, meta, plot;
    std::string rpe_unit = "f";
    double max_diff = 0.02, offset = 0, rpe_delta = 1, loop_radius = 5;
    bool no_kitti = false, json = false;
  };
  auto a = std::make_shared<Args>();
  c->add_option("--gt", a->gt, "Ground truth: KITTI poses, TUM file, groundtruth.csv, or a dataset folder")->required();
  c->add_option("--est", a->est, "Estimated trajectory (KITTI 3x4 or TUM)");
  c->add_option("--gt-format", a->gt_format, "auto, kitti, tum or planar")->capture_default_str();
  c->add_option("--est-format", a->est_format, "auto, kitti, tum or planar")->capture_default_str();
  c->add_option("--est-times", a->est_times, "times.txt giving a bare KITTI estimate its timestamps");
  c->add_option("--align", a->align, "ATE alignment: se3 (stereo), sim3 (monocular), 2d, 2d-sim, none")->capture_default_str();
  c->add_option("--up", a->up, "Up axis for planar alignment and plots: x,y,z,-x,-y,-z (default -y for KITTI, else z)");
  c->add_option("--max-diff", a->max_diff, "Timestamp association tolerance, s")->capture_default_str();
  c->add_option("--offset", a->offset, "Time offset added to the estimate, s")->capture_default_str();
  c->add_option("--rpe-delta", a->rpe_delta, "RPE pair distance")->capture_default_str();
  c->add_option("--rpe-unit", a->rpe_unit, "RPE delta unit: f (frames), s (seconds), m (metres)")->capture_default_str();
  c->add_flag("--no-kitti", a->no_kitti, "Skip the KITTI segment errors");
  c->add_option("--map", a->map, "Experience map nodes, CSV with frame,x,y (topological map error)");
  c->add_option("--map-align", a->map_align, "Map alignment: 2d-sim (default), 2d, sim3, se3")->capture_default_str();
  c->add_option("--loops", a->loops, "Loop closures, CSV with frame,matched_frame (precision/recall)");
  c->add_option("--meta", a->meta, "meta.json listing the revisits (default: the --gt folder's)");
  c->add_option("--loop-radius", a->loop_radius, "A loop closure is right within this distance, m")->capture_default_str();
  c->add_option("--plot", a->plot, "Write a top-view plot (PNG) of estimate and ground truth");
  c->add_flag("--json", a->json, "Machine-readable result (adequa.eval/1)");
  c->callback([a] {
    eval::EvalOptions o;
    o.gt = a->gt;
    o.est = a->est;
    o.gt_format = eval::parse_trajectory_format(a->gt_format);
    o.est_format = eval::parse_trajectory_format(a->est_format);
    o.est_times = a->est_times;
    o.align = eval::parse_align_mode(a->align);
    o.up = a->up;
    o.max_diff = a->max_diff;
    o.offset = a->offset;
    o.rpe.delta = a->rpe_delta;
    if (a->rpe_unit.size() != 1) throw InputError("--rpe-unit", "\"" + a->rpe_unit + "\"", "f, s or m");
    o.rpe.unit = a->rpe_unit[0];
    o.kitti = !a->no_kitti;
    o.map_nodes = a->map;
    o.map_align = eval::parse_align_mode(a->map_align);
    o.loops = a->loops;
    o.meta = a->meta;
    o.loop_radius = a->loop_radius;
    if (!a->plot.empty()) a->plot = check_output_file(a->plot, "--plot").string();
    json r = eval::evaluate(o);
    bool plot_failed = false;
    if (!a->plot.empty()) {
      if (!r.contains("plot")) throw InputError("--plot", "no trajectory estimate", "--est to plot");
      plot_failed = !run_plot("trajectory", eval::plot_data(r), a->plot);
      r["plot_file"] = plot_failed ? json(nullptr) : json(a->plot);
    }
    if (a->json) {
      json out = r;
      out.erase("plot");
      print_json(out);
    } else {
      std::cout << eval::format_report(r);
    }
    // The evaluation is printed, but the plot asked for is not there: not a success (issue 23).
    if (plot_failed) throw ResultFailure("--plot " + a->plot + ": the plot was not drawn (see the message above)");
  });
}

}  // namespace
ADEQUA_COMMANDS(register_eval);
}  // namespace adequa::cli
