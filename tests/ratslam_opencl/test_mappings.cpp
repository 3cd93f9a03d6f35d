// Every one of the 32 mappings of RatSLAM's FB1–FB5 over {cpu, opencl} runs the rendered dataset
// through the executor, with goals set so that FB4 plans paths, and gives the cpu's experience
// map: the same template, experience and link counts in every mapping and the same goals,
// waypoints and goal counters; the same poses bit for bit while FB4 and FB5 run on the cpu,
// within 1e-9 m with FB4 on the device (its integration's cos/sin are the device's), and within a
// stated tolerance when FB5 runs the flagged Jacobi relaxation on the device. Every transfer is
// recorded with the bytes of its edge.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include <unistd.h>

#include "algorithms/ratslam/algorithm.hpp"
#include "algorithms/ratslam/opencl/opencl_blocks.hpp"
#include "common.hpp"
#include "harness/exec/executor.hpp"
#include "harness/exec/recorders.hpp"
#include "harness/util/error.hpp"

using namespace adequa;
using namespace adequa::ratslam;
using namespace adequa::ratslam::testing;
namespace fs = std::filesystem;

namespace {

struct XferLog final : Observer {
  std::mutex mu;
  std::vector<TransferEvent> xfers;
  std::map<std::string, int> device_timed;  // block → frames with a device time
  void on_transfer_end(const TransferEvent& e) override {
    std::lock_guard lk(mu);
    xfers.push_back(e);
  }
  void on_block_end(const BlockEvent& e) override {
    std::lock_guard lk(mu);
    if (e.device_ns >= 0) device_timed[e.block->id]++;
  }
};

struct Outcome {
  RunRecord record;
  std::vector<TransferEvent> xfers;
  std::map<std::string, int> device_timed;
  std::vector<NavMsg> nav;  // FB4's navigation output, per frame (as the Sink received it)
};

// The Sink with a tap on its nav input: the run record keeps only the last frame's.
class NavTap final : public BlockImpl {
 public:
  NavTap(std::unique_ptr<BlockImpl> inner, std::vector<NavMsg>* out) : inner_(std::move(inner)), out_(out) {}
  void prepare(BlockContext& ctx) override { inner_->prepare(ctx); }
  void process(BlockContext& ctx) override {
    inner_->process(ctx);
    auto n = ctx.input_as<NavMsg>("nav");
    if (!n.empty()) out_->push_back(n[0]);
  }

 private:
  std::unique_ptr<BlockImpl> inner_;
  std::vector<NavMsg>* out_;
};

Outcome run_mapping(RatSlamAlgorithm& algo, const Mapping& m, const fs::path& records_dir = {}, const std::string& model = "sync") {
  Platform p = Platform::local_default(true);
  std::vector<NavMsg> nav;
  Executor ex(algo.graph(), p, m, [&](const BlockSpec& b, Unit& u) {
    std::unique_ptr<BlockImpl> impl = algo.make_block(b, u);
    if (b.id == "Sink") impl = std::make_unique<NavTap>(std::move(impl), &nav);
    return impl;
  });
  XferLog log;
  ex.add_observer(&log);
  std::unique_ptr<CsvRecorder> csv;
  if (!records_dir.empty()) {
    csv = std::make_unique<CsvRecorder>(records_dir);
    ex.add_observer(csv.get());
  }
  ex.before_run = [&](int r) { algo.begin_run(r); };
  // No end_run: the test reads the run's record (algo.record()) instead of its output files.
  ExecOptions eo;
  eo.frames = std::int64_t(algo.frames_available());
  eo.progress = false;
  eo.model = model;
  ex.execute(eo);
  return {algo.record(), log.xfers, log.device_timed, nav};
}

const char* const kBlocks[] = {"FB1", "FB2", "FB3", "FB4", "FB5"};
constexpr int kNumBlocks = 5;
constexpr unsigned kFb4 = 8u, kFb5 = 16u;

Mapping mapping_for(const Graph& g, unsigned bits) {
  Mapping m;
  for (const auto& b : g.blocks) m.assignment[b.id] = "cpu0";
  for (int k = 0; k < kNumBlocks; ++k)
    if (bits & (1u << k)) m.assignment[kBlocks[k]] = "ocl0";
  return m;
}

std::string describe(unsigned bits) {
  std::string s;
  for (int k = 0; k < kNumBlocks; ++k) s += std::string(k ? " " : "") + kBlocks[k] + "=" + ((bits & (1u << k)) ? "opencl" : "cpu");
  return s;
}

double max_pose_difference(const RunRecord& a, const RunRecord& b) {
  double d = 0;
  for (std::size_t i = 0; i < std::min(a.nodes.size(), b.nodes.size()); ++i) {
    d = std::max(d, std::hypot(a.nodes[i].x - b.nodes[i].x, a.nodes[i].y - b.nodes[i].y));
  }
  return d;
}

double map_extent(const RunRecord& r) {
  double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
  for (const Experience& e : r.nodes) {
    lo_x = std::min(lo_x, e.x), hi_x = std::max(hi_x, e.x), lo_y = std::min(lo_y, e.y), hi_y = std::max(hi_y, e.y);
  }
  return std::max(hi_x - lo_x, hi_y - lo_y);
}

// The map-snapshot edges declare a nominal size (500 experiences); they carry the map's actual
// size, n·sizeof(Experience) or n·sizeof(Link). Every other edge carries exactly its declared bytes.
void check_transfer_bytes(const Outcome& o, const std::string& what) {
  for (const TransferEvent& e : o.xfers) {
    if (e.edge->port == "map_nodes") {
      EXPECT_EQ(e.bytes % sizeof(Experience), 0u) << what << " " << e.label();
    } else if (e.edge->port == "map_links") {
      EXPECT_EQ(e.bytes % sizeof(Link), 0u) << what << " " << e.label();
    } else {
      ASSERT_EQ(e.bytes, e.edge->bytes) << what << " " << e.label() << " frame " << e.frame;
    }
  }
}

// Pose tolerance of the flagged Jacobi relaxation against the cpu's Gauss–Seidel: 1% of the map's
// extent (measured here: 0.049 m over a 39.4 m map, 0.12%; 0.11 m over 39.6 m, 0.28%, with 240 frames).
constexpr double kJacobiTolerance = 0.01;

// Pose tolerance with FB4 on the device while FB5 runs the cpu's Gauss–Seidel: the device's
// cos/sin in the odometry integration may differ from the host's in the last bits.
constexpr double kFb4Tolerance = 1e-9;

// Goals every 30 frames: FB4 plans a path on the map of the frame before, so the planning runs
// several times over the dataset's two laps.
Config goal_config() { return small_config({{"goal_every_frames", 30}}); }

// FB4's outputs per frame, against a reference run: the same goal and waypoint ids and counters,
// the subgoal within `tol` (metres, radians).
void expect_same_navigation(const Outcome& o, const Outcome& ref, double tol) {
  ASSERT_EQ(o.nav.size(), ref.nav.size());
  for (std::size_t f = 0; f < o.nav.size(); ++f) {
    const NavMsg &a = o.nav[f], &b = ref.nav[f];
    ASSERT_EQ(a.goal, b.goal) << "frame " << f;
    ASSERT_EQ(a.waypoint, b.waypoint) << "frame " << f;
    ASSERT_EQ(a.goals_set, b.goals_set) << "frame " << f;
    ASSERT_EQ(a.reached, b.reached) << "frame " << f;
    ASSERT_EQ(a.timed_out, b.timed_out) << "frame " << f;
    ASSERT_EQ(a.unreachable, b.unreachable) << "frame " << f;
    ASSERT_NEAR(a.subgoal_distance, b.subgoal_distance, tol) << "frame " << f;
    ASSERT_NEAR(a.subgoal_bearing, b.subgoal_bearing, tol) << "frame " << f;
  }
}

// The edges into and out of FB4 that cross spaces in this mapping were copied, every frame they
// carry data, with their declared bytes (the map snapshot: its actual size, whole records).
void check_fb4_transfers(const Outcome& o, const Graph& g, unsigned bits) {
  const bool fb4 = bits & kFb4;
  // A port's value is copied once per destination space (the event names the first edge it
  // serves), so copies are counted per port and destination space.
  std::map<std::string, int> copies;
  for (const TransferEvent& e : o.xfers) ++copies[e.edge->from + "." + e.edge->port + "->" + e.to_space];
  const auto frames = int(o.record.frames.size());
  for (const auto& e : g.edges) {
    if (e.to != "FB4" && e.from != "FB4") continue;
    const std::string other = e.to == "FB4" ? e.from : e.to;
    bool other_device = false;
    for (int k = 0; k < kNumBlocks; ++k)
      if (other == kBlocks[k]) other_device = bits & (1u << k);
    const bool to_device = e.to == "FB4" ? fb4 : other_device;
    const std::string key = e.from + "." + e.port + "->" + (to_device ? "ocl0" : "host");
    if (fb4 == other_device) {
      if (e.from != "Source") {  // (FB3 on the device may need Source.odom there)
        EXPECT_EQ(copies[key], 0) << key << " stays in one memory space";
      }
    } else {
      // Delay-1 edges carry nothing on frame 0.
      EXPECT_GE(copies[key], frames - 1) << key;
    }
  }
}

}  // namespace

TEST(RatslamOpenClMappings, EveryMappingGivesTheCpuMap) {
  REQUIRE_OPENCL_DEVICE();
  auto ds = small_panoramic_dataset();
  RatSlamAlgorithm algo(goal_config(), ds);
  const Graph& g = algo.graph();
  for (const char* id : kBlocks) ASSERT_TRUE(g.blocks[g.index_of(id)].has_kind("opencl")) << id;
  EXPECT_EQ(g.blocks[g.index_of("FB5")].params.value("opencl_relaxation", ""), "jacobi");

  const Outcome ref = run_mapping(algo, mapping_for(g, 0));
  ASSERT_GT(ref.record.templates, 20u);
  ASSERT_GT(ref.record.nodes.size(), 20u);
  ASSERT_GT(ref.record.last_state.loop_closures, 0u) << "the dataset must close loops for the test to mean something";
  EXPECT_TRUE(ref.xfers.empty());
  // FB4's planning ran: goals were set and planned towards (waypoints on several frames).
  ASSERT_EQ(ref.nav.size(), ref.record.frames.size());
  ASSERT_GT(ref.record.nav.goals_set, 2u);
  int waypoint_frames = 0;
  for (const NavMsg& n : ref.nav) waypoint_frames += n.waypoint >= 0;
  ASSERT_GT(waypoint_frames, 10);
  EXPECT_GT(ref.record.nav.reached + ref.record.nav.timed_out + ref.record.nav.unreachable, 0u) << "some goal must end";
  std::printf("[ info ] goals: %u set, %u reached, %u timed out, %u unreachable; a waypoint on %d of %zu frames\n", ref.record.nav.goals_set,
              ref.record.nav.reached, ref.record.nav.timed_out, ref.record.nav.unreachable, waypoint_frames, ref.nav.size());
  const double extent = map_extent(ref.record);
  const Outcome* jacobi_ref = nullptr;
  Outcome jacobi_first;
  double fb4_worst = 0;
  for (unsigned bits = 1; bits < 32; ++bits) {
    const std::string what = describe(bits);
    SCOPED_TRACE(what);
    // Both execution models: odd mappings asynchronous.
    Outcome o = run_mapping(algo, mapping_for(g, bits), {}, (bits & 1u) ? "async" : "sync");
    const RunRecord& r = o.record;
    ASSERT_EQ(r.frames.size(), ref.record.frames.size());
    EXPECT_EQ(r.templates, ref.record.templates);
    ASSERT_EQ(r.nodes.size(), ref.record.nodes.size());
    ASSERT_EQ(r.links.size(), ref.record.links.size());
    EXPECT_EQ(r.last_state.loop_closures, ref.record.last_state.loop_closures);
    for (std::size_t i = 0; i < r.links.size(); ++i) {
      ASSERT_EQ(r.links[i].from, ref.record.links[i].from) << i;
      ASSERT_EQ(r.links[i].to, ref.record.links[i].to) << i;
    }
    for (std::size_t f = 0; f < r.frames.size(); ++f) {
      ASSERT_EQ(r.frames[f].experience, ref.record.frames[f].experience) << "frame " << f;
      ASSERT_EQ(r.frames[f].templates, ref.record.frames[f].templates) << "frame " << f;
    }
    const bool fb4_device = bits & kFb4, fb5_device = bits & kFb5;
    if (!fb5_device) {
      // FB1–FB3 on the device give the cpu's bits, so the Gauss–Seidel map is the same map; FB4's
      // device integration is within its tolerance.
      const double d = max_pose_difference(r, ref.record);
      if (!fb4_device) {
        EXPECT_EQ(d, 0.0);
      } else {
        EXPECT_LE(d, kFb4Tolerance) << "FB4 on the device";
        fb4_worst = std::max(fb4_worst, d);
      }
      expect_same_navigation(o, ref, fb4_device ? kFb4Tolerance : 0.0);
    } else {
      const double d = max_pose_difference(r, ref.record);
      EXPECT_LE(d, kJacobiTolerance * extent) << "Jacobi vs Gauss–Seidel: " << d << " m over a map of " << extent << " m";
      RecordProperty("jacobi_max_pose_difference_m_" + std::to_string(bits), std::to_string(d));
      if (!jacobi_ref) {
        jacobi_first = o;
        jacobi_ref = &jacobi_first;
        std::printf("[ info ] Jacobi (FB5 opencl) vs Gauss-Seidel: max node difference %.3f m over a %.1f m map (%zu nodes, %zu links)\n",
                    d, extent, r.nodes.size(), r.links.size());
      } else {
        // Every mapping with FB5 on the device runs the same Jacobi iterations on the same map
        // and so plans the same way.
        EXPECT_LE(max_pose_difference(r, jacobi_ref->record), 1e-9);
        expect_same_navigation(o, *jacobi_ref, 1e-9);
      }
      EXPECT_EQ(r.nav.goals_set, ref.record.nav.goals_set);
    }
    // Blocks on the device report a device time every frame.
    for (int k = 0; k < kNumBlocks; ++k)
      if (bits & (1u << k)) {
        EXPECT_EQ(o.device_timed[kBlocks[k]], int(r.frames.size())) << kBlocks[k];
      }
    EXPECT_FALSE(o.xfers.empty());
    check_transfer_bytes(o, what);
    check_fb4_transfers(o, g, bits);
  }
  std::printf("[ info ] FB4 on the device (FB5 on the cpu): max node difference %.3g m\n", fb4_worst);
}

TEST(RatslamOpenClMappings, Fb4OnTheDeviceGivesTheCpuMapInCompat) {
  // --compat openratslam: link times are cumulative (τ never reset) and the first SET returns
  // early, so FB4's device accumulator and path costs take the other branches.
  REQUIRE_OPENCL_DEVICE();
  auto ds = small_panoramic_dataset();
  RatSlamAlgorithm algo(load_config("new_college", "openratslam", {{"exp_loops", 20}, {"goal_every_frames", 30}}), ds);
  const Graph& g = algo.graph();
  const Outcome ref = run_mapping(algo, mapping_for(g, 0));
  ASSERT_GT(ref.record.nav.goals_set, 2u);
  const Outcome o = run_mapping(algo, mapping_for(g, kFb4), {}, "async");
  ASSERT_EQ(o.record.nodes.size(), ref.record.nodes.size());
  ASSERT_EQ(o.record.links.size(), ref.record.links.size());
  for (std::size_t i = 0; i < o.record.links.size(); ++i) EXPECT_EQ(o.record.links[i].t, ref.record.links[i].t) << i;  // sums of dt
  EXPECT_LE(max_pose_difference(o.record, ref.record), kFb4Tolerance);
  expect_same_navigation(o, ref, kFb4Tolerance);
  check_transfer_bytes(o, "compat FB4=opencl");
  check_fb4_transfers(o, g, kFb4);
}

TEST(RatslamOpenClMappings, AccelModeRecordsEveryTransferWithItsBytes) {
  REQUIRE_OPENCL_DEVICE();
  auto ds = small_panoramic_dataset();
  RatSlamAlgorithm algo(small_config(), ds);
  const Graph& g = algo.graph();
  Platform p = Platform::local_default(true);
  auto m = algo.accel_mapping(p);
  ASSERT_TRUE(m.has_value());
  for (const char* id : kBlocks) EXPECT_EQ(m->assignment.at(id), "ocl0") << id;
  for (const char* id : {"Source", "Sink"}) EXPECT_EQ(m->assignment.at(id), "cpu0") << id;
  EXPECT_FALSE(algo.accel_mapping(Platform::local_default(false)).has_value());

  const fs::path dir = fs::temp_directory_path() / ("adequa-ratslam-opencl-rec-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const Outcome o = run_mapping(algo, *m, dir, "async");
  check_transfer_bytes(o, "accel (async)");
  // records.csv: one xfer row per crossing edge and frame, with the bytes column filled in.
  std::ifstream in(dir / "records.csv");
  ASSERT_TRUE(in) << (dir / "records.csv");
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line.rfind("run,frame,block,unit,start_ns,end_ns,bytes", 0), 0u) << line;
  std::map<std::string, std::uint64_t> declared;
  for (const auto& e : g.edges) declared["xfer:host->ocl0:" + e.from + "." + e.port] = e.bytes, declared["xfer:ocl0->host:" + e.from + "." + e.port] = e.bytes;
  std::map<std::string, int> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> col;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) col.push_back(c);
    ASSERT_GE(col.size(), 7u) << line;
    if (col[2].rfind("xfer:", 0) != 0) continue;
    ++rows[col[2]];
    ASSERT_TRUE(declared.count(col[2])) << line;
    if (col[2].find(".map_") == std::string::npos) {
      EXPECT_EQ(std::stoull(col[6]), declared[col[2]]) << line;
    }
  }
  const int frames = int(ds->size());
  // Source → FB1 (image), odometry → FB3 and FB4, FB1 → Sink, FB5 → Sink (state and map, one
  // copy per frame each), FB4 → Sink (pose, nav); FB3 → FB5 and FB4 ⇄ FB5 stay on the device.
  for (const char* x : {"xfer:host->ocl0:Source.image", "xfer:host->ocl0:Source.odom", "xfer:ocl0->host:FB1.match",
                        "xfer:ocl0->host:FB5.state", "xfer:ocl0->host:FB5.map_nodes", "xfer:ocl0->host:FB4.pose",
                        "xfer:ocl0->host:FB4.nav"})
    EXPECT_GE(rows[x], frames - 1) << x;
  for (const char* x : {"xfer:ocl0->host:FB3.action", "xfer:host->ocl0:FB4.acc", "xfer:ocl0->host:FB4.acc"})
    EXPECT_EQ(rows.count(x), 0u) << x << " stays on the device";
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(RatslamOpenClMappings, BlocksWithoutAnOpenClKindAreRejected) {
  // The cpu-pinned Source and Sink (and VO) have no opencl implementation: the factory says so,
  // naming the block.
  const Config c = small_config();
  for (const char* id : {"Source", "VO", "Sink"}) {
    EXPECT_FALSE(has_opencl_block(id)) << id;
    try {
      make_opencl_block(id, c);
      ADD_FAILURE() << id;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(id), std::string::npos) << e.what();
    }
  }
}
