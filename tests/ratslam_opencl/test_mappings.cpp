// Every mapping of RatSLAM's FB1, FB2, FB3, FB5 over {cpu, opencl} (FB4 has no opencl kind: it
// stays on the cpu) runs the rendered dataset through the executor and gives the cpu's
// experience map: the same template, experience and link counts in every mapping; the same poses
// bit for bit while FB5 runs on the cpu; poses within a stated tolerance when FB5 runs the
// flagged Jacobi relaxation on the device. Every transfer is recorded with the bytes of its edge.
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
};

Outcome run_mapping(RatSlamAlgorithm& algo, const Mapping& m, const fs::path& records_dir = {}, const std::string& model = "sync") {
  Platform p = Platform::local_default(true);
  Executor ex(algo.graph(), p, m, [&](const BlockSpec& b, Unit& u) { return algo.make_block(b, u); });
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
  return {algo.record(), log.xfers, log.device_timed};
}

const char* const kBlocks[] = {"FB1", "FB2", "FB3", "FB5"};

Mapping mapping_for(const Graph& g, unsigned bits) {
  Mapping m;
  for (const auto& b : g.blocks) m.assignment[b.id] = "cpu0";
  for (int k = 0; k < 4; ++k)
    if (bits & (1u << k)) m.assignment[kBlocks[k]] = "ocl0";
  return m;
}

std::string describe(unsigned bits) {
  std::string s;
  for (int k = 0; k < 4; ++k) s += std::string(k ? " " : "") + kBlocks[k] + "=" + ((bits & (1u << k)) ? "opencl" : "cpu");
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

}  // namespace

TEST(RatslamOpenClMappings, EveryMappingGivesTheCpuMap) {
  REQUIRE_OPENCL_DEVICE();
  auto ds = small_panoramic_dataset();
  RatSlamAlgorithm algo(small_config(), ds);
  const Graph& g = algo.graph();
  for (const char* id : kBlocks) ASSERT_TRUE(g.blocks[g.index_of(id)].has_kind("opencl")) << id;
  ASSERT_FALSE(g.blocks[g.index_of("FB4")].has_kind("opencl"));
  EXPECT_EQ(g.blocks[g.index_of("FB5")].params.value("opencl_relaxation", ""), "jacobi");

  const Outcome ref = run_mapping(algo, mapping_for(g, 0));
  ASSERT_GT(ref.record.templates, 20u);
  ASSERT_GT(ref.record.nodes.size(), 20u);
  ASSERT_GT(ref.record.last_state.loop_closures, 0u) << "the dataset must close loops for the test to mean something";
  EXPECT_TRUE(ref.xfers.empty());
  const double extent = map_extent(ref.record);
  const RunRecord* jacobi_ref = nullptr;
  Outcome jacobi_first;
  for (unsigned bits = 1; bits < 16; ++bits) {
    const std::string what = describe(bits);
    SCOPED_TRACE(what);
    Outcome o = run_mapping(algo, mapping_for(g, bits));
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
    const bool fb5_device = bits & 8u;
    if (!fb5_device) {
      // FB1–FB3 on the device give the cpu's bits, so the Gauss–Seidel map is the same map.
      EXPECT_EQ(max_pose_difference(r, ref.record), 0.0);
    } else {
      const double d = max_pose_difference(r, ref.record);
      EXPECT_LE(d, kJacobiTolerance * extent) << "Jacobi vs Gauss–Seidel: " << d << " m over a map of " << extent << " m";
      RecordProperty("jacobi_max_pose_difference_m_" + std::to_string(bits), std::to_string(d));
      if (!jacobi_ref) {
        jacobi_first = o;
        jacobi_ref = &jacobi_first.record;
        std::printf("[ info ] Jacobi (FB5 opencl) vs Gauss-Seidel: max node difference %.3f m over a %.1f m map (%zu nodes, %zu links)\n",
                    d, extent, r.nodes.size(), r.links.size());
      } else {
        // Every mapping with FB5 on the device runs the same Jacobi iterations on the same map.
        EXPECT_LE(max_pose_difference(r, *jacobi_ref), 1e-9);
      }
    }
    // Blocks on the device report a device time every frame.
    for (int k = 0; k < 4; ++k)
      if (bits & (1u << k)) {
        EXPECT_EQ(o.device_timed[kBlocks[k]], int(r.frames.size())) << kBlocks[k];
      }
    EXPECT_FALSE(o.xfers.empty());
    check_transfer_bytes(o, what);
  }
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
  for (const char* id : {"Source", "FB4", "Sink"}) EXPECT_EQ(m->assignment.at(id), "cpu0") << id;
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
  // Source → FB1 (image), odometry → FB3, FB1 → Sink, FB3 → FB5 stays on the device, FB5 → FB4
  // and Sink (state and map, one copy per frame each), FB4 → FB5 (acc).
  for (const char* x : {"xfer:host->ocl0:Source.image", "xfer:host->ocl0:Source.odom", "xfer:ocl0->host:FB1.match",
                        "xfer:ocl0->host:FB5.state", "xfer:ocl0->host:FB5.map_nodes", "xfer:host->ocl0:FB4.acc"})
    EXPECT_GE(rows[x], frames - 1) << x;
  EXPECT_EQ(rows.count("xfer:ocl0->host:FB3.action"), 0u) << "FB3 → FB5 stays on the device";
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(RatslamOpenClMappings, BlocksWithoutAnOpenClKindAreRejected) {
  // FB4 (sequential: integration, Dijkstra) and the cpu-pinned Source and Sink have no opencl
  // implementation: the factory says so, naming the block.
  const Config c = small_config();
  for (const char* id : {"FB4", "Source", "Sink"}) {
    EXPECT_FALSE(has_opencl_block(id)) << id;
    try {
      make_opencl_block(id, c);
      ADD_FAILURE() << id;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(id), std::string::npos) << e.what();
    }
  }
}
