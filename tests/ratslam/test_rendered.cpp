// RatSLAM on panoramas from the harness renderer (harness/data/synth): the column sense of the
// panoramas against FB1's heading and the VO rotation (ratslam.md §2.3, §5), and a full run over
// a rendered three-lap dataset opened through open_dataset and driven by the executor.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/visual_odometry.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/data/synth/render.hpp"
#include "harness/data/synth/world.hpp"
#include "run_helpers.hpp"

namespace adequa::ratslam {
namespace {
namespace fs = std::filesystem;
namespace sw = adequa::synthworld;
constexpr double kPi = std::numbers::pi;

// The renderer's panoramic world and a pose on its route.
struct Scene {
  sw::World world;
  sw::PlanarPose pose;
  Scene() : world(sw::world_params_for(options())), pose(world.route().pose(world.start_s() + 20)) {}
  static sw::SynthOptions options() {
    sw::SynthOptions o;
    o.kind = sw::RigKind::Panoramic;
    o.seed = 5;
    return o;
  }
  cv::Mat render(double yaw_offset, int width = 600, int height = 150) const {
    sw::CylinderCamera cam;
    cam.width = width;
    cam.height = height;
    sw::RenderOptions ro;
    ro.noise_sigma = 0;  // the turned image is then exactly a column shift of the first
    return sw::render(world, cam, sw::CameraPose{pose.x, pose.y, 1.5, pose.yaw + yaw_offset}, ro);
  }
};

const Scene& scene() {
  static Scene s;
  return s;
}

// Turning in place by +δ (counter-clockwise, the sense of positive ω and of the pose cells'
// θ index): FB1 must report rel = +δ for the turned view against the template learnt before the
// turn, so that FB2 injects at θ_v + δ (§3.3). The renderer's columns run clockwise; the
// reference's formula rel = +2π·o/X presumes counter-clockwise columns and gives −δ, which
// --compat openratslam keeps.
TEST(RatslamRendered, TurnInPlaceGivesHeadingOfTheRightSign) {
  const Config nc = load_config("new_college", "");
  const cv::Mat before = scene().render(0);
  ASSERT_EQ(before.cols, 600);
  for (bool compat : {false, true}) {
    for (double deg : {60.0, -60.0, 90.0, -150.0}) {
      SCOPED_TRACE(std::string(compat ? "compat " : "fixed ") + std::to_string(deg) + " deg");
      const double delta = deg * kPi / 180;
      LocalView lv(nc.lv, Behaviour{compat});
      std::vector<float> v(600);
      double mean = lv.preprocess(before.data, before.cols, before.rows, before.step, v.data());
      ASSERT_TRUE(lv.process(v.data(), mean, nullptr).learnt);
      const cv::Mat after = scene().render(delta);
      mean = lv.preprocess(after.data, after.cols, after.rows, after.step, v.data());
      const ViewResult r = lv.process(v.data(), mean, nullptr);
      EXPECT_FALSE(r.learnt);
      EXPECT_EQ(r.vt, 0u);
      // 30° steps of 600 px are 10 whole view columns; the renderer is not exactly shift-invariant
      // (texture filtering follows the rays), so the match is close, not exact.
      EXPECT_LT(r.error, 0.2 * nc.lv.match_threshold);
      EXPECT_NEAR(r.rel_rad, compat ? -delta : delta, 1e-9);
    }
  }
}

// The scanline VO on the same panoramas (a 360° field of view over the full width): a turn by
// +δ between two frames is ω·dt = +δ — the VO's sign already agrees with clockwise columns.
TEST(RatslamRendered, VisualOdometryRotationHasTheTurnsSign) {
  VisualOdometryParams p;
  p.camera_fov_deg = 360;
  p.camera_hz = 10;
  for (double px : {5.0, -12.0, 30.0}) {
    SCOPED_TRACE(std::to_string(px) + " px");
    const double delta = px * 2 * kPi / 600;
    VisualOdometry vo(p, Behaviour{});
    const cv::Mat a = scene().render(0), b = scene().render(delta);
    EXPECT_FALSE(vo.process(a.data, a.cols, a.rows, a.step).valid);
    const VisualOdometry::Output o = vo.process(b.data, b.cols, b.rows, b.step);
    ASSERT_TRUE(o.valid);
    EXPECT_NEAR(o.omega / p.camera_hz, delta, 1e-9);
  }
}

// A rendered three-lap panoramic dataset (240×40, 920 frames, drifting wheel odometry, lighting
// changing per lap), opened with open_dataset and run through the executor with the New College
// preset: loops close on every revisit lap and the relaxed map beats dead reckoning.
TEST(RatslamRendered, ThreeRenderedLapsThroughOpenDataset) {
  const fs::path dir = fs::temp_directory_path() / ("ratslam_rendered_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sw::SynthOptions o;
  o.kind = sw::RigKind::Panoramic;
  o.seed = 5;
  o.laps = 3;
  o.frames = 920;  // 306.7 frames per lap: revisits fall between the first lap's positions
  o.speed = 4.0;  // 0.4 m per frame: 0.4 pose cells per step with pc_cell_x_size 1
  o.width = 240;
  o.height = 40;
  o.progress = false;
  const json meta = sw::generate_dataset(o, dir);
  std::shared_ptr<const Dataset> ds = open_dataset(dir.string());
  ASSERT_EQ(ds->size(), 920u);
  ASSERT_TRUE(ds->has_ground_truth());
  const double lap = 920.0 / 3;
  for (std::string compat : {"", "openratslam"}) {
    SCOPED_TRACE("compat=" + compat);
    testing::RunOutput r = testing::run_ratslam(ds, "new_college", compat, "cpu");
    const int templates = r.summary["templates"].get<int>(), experiences = r.summary["experiences"].get<int>();
    const int links = r.summary["links"].get<int>(), closures = r.summary["loop_closures"].get<int>();
    const double map_err = r.summary["map_error_m"].get<double>(), odo_err = r.summary["odometry_error_m"].get<double>();
    std::printf("[rendered %s] templates %d experiences %d links %d loop closures %d map error %.3f m odometry error %.3f m\n",
                compat.empty() ? "fixed" : compat.c_str(), templates, experiences, links, closures, map_err, odo_err);
    EXPECT_GT(templates, 30);
    EXPECT_GT(experiences, 30);
    EXPECT_GE(closures, 1);
    EXPECT_LT(map_err, 0.5 * odo_err);
    // Relocalisation on every revisit lap: frames whose action is a CREATE_EDGE to an experience
    // of an earlier lap (a revisit along the first lap's chain re-enters existing links, so only
    // the first of them adds one and counts in loop_closures).
    for (int k = 1; k < 3; ++k) {
      int n = 0;
      for (const FrameRecord& f : r.record.frames)
        if (f.frame >= k * lap && f.frame < (k + 1) * lap && f.action == std::uint32_t(Action::CreateEdge) &&
            double(r.record.nodes[f.experience].frame) < double(f.frame) - lap / 2)
          ++n;
      std::printf("  lap %d: %d CREATE_EDGEs to experiences of an earlier lap\n", k + 1, n);
      EXPECT_GE(n, 10) << "lap " << k + 1;
    }
  }
  fs::remove_all(dir);
}

// --compat openratslam against the reference core (issue 18): OpenRatSLAM's own three core classes,
// driven with the New College preset on `adequa dataset synth --kind panoramic --frames 3000 --laps 3
// --seed 1`, end with 310 templates, 311 experiences, 311 links and 1 loop closure, experience 310
// created at frame 999 (the reference run is the issue's; it is not built here). Compat without the
// path-integration corner leak (§8.7) closed a loop to experience 0 there instead (310 experiences).
TEST(RatslamRendered, CompatGivesTheReferenceExperienceSequence) {
  const fs::path dir = fs::temp_directory_path() / ("ratslam_reference_world_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sw::SynthOptions o;  // the command's defaults
  o.kind = sw::RigKind::Panoramic;
  o.seed = 1;
  o.laps = 3;
  o.frames = 3000;
  o.progress = false;
  sw::generate_dataset(o, dir);
  std::shared_ptr<const Dataset> ds = open_dataset(dir.string());
  ASSERT_EQ(ds->size(), 3000u);
  testing::RunOutput r = testing::run_ratslam(ds, "new_college", "openratslam", "cpu");
  EXPECT_EQ(r.summary["templates"].get<int>(), 310);
  EXPECT_EQ(r.summary["experiences"].get<int>(), 311);
  EXPECT_EQ(r.summary["links"].get<int>(), 311);
  EXPECT_EQ(r.summary["loop_closures"].get<int>(), 1);
  ASSERT_GT(r.record.nodes.size(), 310u);
  EXPECT_EQ(r.record.nodes[310].frame, 999);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace adequa::ratslam
