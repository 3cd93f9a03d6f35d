#pragma once
// RatSLAM on an OpenCL device (issue 8): the state and kernels of FB1 (local view), FB2 (view-cell
// records), FB3 (pose-cell network), FB4 (map update, path to goal) and FB5's parallel
// relaxation, as engines that the opencl blocks (opencl_blocks.hpp), the tests and the benchmark
// drive. State stays in device buffers
// between frames; each engine enqueues on the unit's in-order queue and reads back only the few
// bytes its host side needs (the store size, the packet-centre sums, the poses an action uses).
//
// What runs where, and why (the paper's Fig. 6 moved these blocks to the GPU):
//   FB1  device: crop/subsample/normalise, all templates × all shifts (a work group per template,
//        reductions in local memory), the best match and the learn decision; templates stay on
//        the device. Bit-identical to the cpu block.
//   FB2  device: the per-template records and their decay (data-parallel over the records) and
//        the injection of §3.3 (one work-item). Bit-identical.
//   FB3  device: injection, excitation and inhibition (separable circular 3-D convolutions),
//        global inhibition, normalisation (tree reduction), path integration, the arg-max and box
//        sums of the packet centre; the activity stays on the device. Host: the launch parameters
//        from the odometry (the per-layer shifts), the 3-atan2 decode of the centre, and the
//        experience decision of §3.5 (sequential, on a list that changes every few frames).
//        Bit-identical except for the normalising total (see kernels.cpp).
//   FB4  device: odometry integration (one work-item; the accumulator stays on the device), the
//        nearest node of a new goal (a reduction), the shortest paths from the current node over
//        the map kept on the device in CSR (Bellman–Ford with double-buffered relaxation; Dijkstra's
//        tree and bits when shortest paths are unique), and the waypoint walk along the
//        predecessors (one work-item) into the NavMsg. Host: the goal list, the reached / timeout
//        / unreachable bookkeeping of §4.5 (it reads back the current and goal poses and the goal's
//        distance), and the CSR, rebuilt from the links appended since the last plan (only those
//        are read back) and uploaded when a plan needs it. The integration's cos/sin are the
//        device's: within 1e-12 m of the host's, not its bits (tests/ratslam_opencl measures it).
//   FB5  host: create node / edge / set (ExperienceMap::apply, the cpu code); device: relaxation
//        by the Jacobi variant — flagged, because Gauss–Seidel's order matters: it gives the same
//        counts and a map within a tolerance of the cpu's, not the same bits.
#ifdef ADEQUA_HAVE_OPENCL
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/messages.hpp"
#include "algorithms/ratslam/params.hpp"
#include "algorithms/ratslam/pose_cells.hpp"
#include "harness/units/opencl.hpp"

namespace adequa::ratslam::opencl {

using adequa::ocl::OpenClUnit;

// A device buffer for block state that grows (doubling) and keeps its contents, copied on the
// device.
class DeviceArray {
 public:
  DeviceArray() = default;
  ~DeviceArray();
  DeviceArray(const DeviceArray&) = delete;
  DeviceArray& operator=(const DeviceArray&) = delete;
  // At least `bytes` (≥ 4) of capacity; zero-filled when first made.
  void reserve(OpenClUnit& u, std::size_t bytes);
  cl_mem mem() const { return m_; }
  std::size_t capacity() const { return cap_; }
  void swap(DeviceArray& o) noexcept {
    std::swap(m_, o.m_);
    std::swap(cap_, o.cap_);
  }

 private:
  cl_mem m_ = nullptr;
  std::size_t cap_ = 0;
};

// The kernels need double precision (the scalar blocks compute their means, errors and sums in
// double). InputError naming the unit and the device when it lacks cl_khr_fp64.
void require_fp64(OpenClUnit& u);
// Work-group size for the single-group kernels: 256, or the largest power of two the device takes.
std::size_t group_size(OpenClUnit& u, std::size_t wanted = 256);
// Blocking read / write of a few bytes at an offset.
void read_bytes(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, void* dst);
void write_bytes(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, const void* src);
// The same, only enqueued: host memory must stay valid until the queue is finished. Every
// blocking call is a round trip to the device, so a block batches its small copies.
void read_later(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, void* dst);
void write_later(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, const void* src);

// FB1 (ratslam.md §2).
class LocalViewDevice {
 public:
  LocalViewDevice(OpenClUnit& u, const LocalViewParams& p, Behaviour b);
  // One frame: image is an ImageHeader + grey pixels (device), match receives the ViewMatchMsg
  // (device, ≥ 32 bytes). Returns the message (read back: the host needs the store size).
  ViewMatchMsg process(cl_mem image, cl_mem match);
  // The stages of process, each only enqueued (for the benchmark's per-kernel times).
  void enqueue_preprocess(cl_mem image);
  void enqueue_compare();
  void enqueue_select(cl_mem match);
  ViewMatchMsg read_match(cl_mem match);
  std::size_t templates() const { return count_; }
  std::vector<float> read_view();
  double read_mean();
  std::vector<float> read_store();  // [n][Y][X]
  // Replaces the store (benchmark, tests): pixels [n][Y][X] and the n means.
  void load_store(const std::vector<float>& pixels, const std::vector<float>& means);

 private:
  OpenClUnit& u_;
  LocalViewParams p_;
  Behaviour b_;
  std::string program_;
  int nshift_ = 0;
  std::size_t wg_one_ = 256, wg_cmp_ = 64;
  std::size_t count_ = 0;
  DeviceArray v_, v2_, view_, stats_, store_, means_, best_sum_, best_off_;
};

// FB2 (§3.3).
class ViewCellsDevice {
 public:
  ViewCellsDevice(OpenClUnit& u, const PoseCellParams& p, Behaviour b);
  // match: ViewMatchMsg (device); centre: CentreMsg (device) or nullptr on the first frame (the
  // initial centre); inject receives the InjectMsg (device, ≥ 48 bytes).
  void process(cl_mem match, cl_mem centre, cl_mem inject);
  std::size_t records() const { return count_; }
  std::vector<double> read_decay();

 private:
  OpenClUnit& u_;
  PoseCellParams p_;
  Behaviour b_;
  std::size_t count_ = 0;  // records after the last frame (read back with the injection)
  DeviceArray x_, y_, th_, decay_, state_;
};

// The per-layer bilinear shift of §3.4.5 for a motion of v metres: sub-steps, and per layer the
// weights (w00, w10, w01, w11) and directions (si, sj); steps == 0 when v == 0.
struct TranslationPlan {
  int steps = 0;
  std::vector<float> weights;  // 4 per layer
  std::vector<int> shifts;     // 3 per layer: si, sj, and the cell whose one-axis wrap terms are dropped (§8.7, compat; −1 for none)
};
TranslationPlan plan_translation(const PoseCellParams& p, Behaviour b, double v);

// FB3's network (§3.4).
class PoseCellsDevice {
 public:
  PoseCellsDevice(OpenClUnit& u, const PoseCellParams& p, Behaviour b);
  void enqueue_inject(cl_mem inject);  // InjectMsg (device)
  void enqueue_attractor();            // steps 1–4
  void enqueue_translate(double v);    // step 5, v in metres
  void enqueue_rotate(double omega);   // step 6, ω in radians
  void enqueue_find_centre();          // step 7 (arg-max and box sums)
  // Steps 1–7 (the scalar PoseCellNetwork::step), then read_centre().
  const PoseCellCentre& step(double v, double omega);
  // Waits, reads the centre sums and decodes the centre; throws as the cpu block does when the
  // activity vanished.
  const PoseCellCentre& read_centre();
  const PoseCellCentre& centre() const { return centre_; }
  std::vector<float> read_activity();
  void write_activity(const std::vector<float>& a);

 private:
  OpenClUnit& u_;
  PoseCellParams p_;
  Behaviour b_;
  std::size_t cells_ = 0, wg_one_ = 256;
  PoseCellCentre centre_;
  TranslationPlan plan_;  // host side of the last translation's table (written without waiting)
  DeviceArray P_, t1_, a_, q_, c_, we_, wi_, sums_, inv_, stats_, tw_, ts_;
};

// FB5 with the flagged parallel relaxation.
class MapDevice {
 public:
  MapDevice(OpenClUnit& u, const ExperienceMapParams& p, Behaviour b);
  // ExperienceMap::process with the relaxation on the device (Jacobi, relax_jacobi below).
  AccumulatorReset process(const ActionResult& a, const Accumulated& acc, std::int64_t frame);
  // exp_loops Jacobi iterations on the device map: one launch (a single work group) while
  // nodes + links ≤ single_group_limit(), else two launches per iteration over the whole device.
  void enqueue_relax();
  std::size_t single_group_limit() const { return single_group_limit_; }
  void set_single_group_limit(std::size_t n) { single_group_limit_ = n; }
  // The map's structure (counts, links, current node; its node poses are stale: the device holds
  // the relaxed ones).
  const ExperienceMap& structure() const { return map_; }
  cl_mem nodes() const { return nodes_.mem(); }
  cl_mem links() const { return links_.mem(); }
  std::vector<Experience> read_nodes();
  // Replaces the map (tests, benchmark): nodes and links as given, no current-node change.
  void load(const std::vector<Experience>& nodes, const std::vector<Link>& links);

 private:
  void fetch_poses(std::initializer_list<std::uint32_t> ids);
  void upload_structure(std::size_t first_node, std::size_t first_link);

  OpenClUnit& u_;
  ExperienceMapParams p_;
  Behaviour b_;
  ExperienceMap map_;
  std::size_t wg_one_ = 256, single_group_limit_ = 16 * 256;
  DeviceArray nodes_, links_, adj_off_, adj_, res_;
};

// FB4 (§4.1, §4.5): the device parts of the experience-map update; MapUpdateOpenCl
// (opencl_blocks.cpp) keeps the goal bookkeeping on the host around them.
class MapUpdateDevice {
 public:
  MapUpdateDevice(OpenClUnit& u, const ExperienceMapParams& p, Behaviour b);
  // §4.1: applies the reset carried by `state` (a MapStateMsg; nullptr on frame 0), integrates
  // `odom` (OdomMsg) when it is valid, writes `acc` (AccumulatedMsg) and `pose` (PoseMsg). Enqueued.
  void enqueue_integrate(cl_mem odom, cl_mem state, cl_mem acc, cl_mem pose);
  // The accumulator state (Δx, Δy, φ, τ, x, y, θ, time); waits.
  std::vector<double> read_accumulator();
  // add_goal's search: the nearest of the n nodes (device Experience array) to node `target`
  // within GoalPlanner::kGoalRadius, or −1; waits.
  std::int64_t nearest(cl_mem nodes, std::size_t n, std::uint32_t target);
  // The device graph: the CSR of the first n_links links of `links` (device Link array) over
  // n_nodes nodes. Only the links appended since the last call are read back; the CSR is rebuilt
  // and uploaded when it changed. A snapshot with fewer links than the graph holds starts anew.
  void update_graph(cl_mem links, std::size_t n_links, std::size_t n_nodes);
  // The same from host links (tests, benchmark): replaces the graph.
  void load_graph(std::size_t n_nodes, const std::vector<Link>& links);
  // Shortest paths from `source` over the device graph (GoalPlanner::shortest_paths): one launch
  // (a single work group) while nodes + arcs ≤ single_group_limit(), else one launch per
  // iteration over the whole device, the change flags read back every few iterations. Returns
  // the iterations run; waits.
  int shortest_paths(std::uint32_t source);
  // After shortest_paths: one distance (POS_INF when unreachable), or all of them and the
  // predecessors (−1 for the source and unreachable nodes); wait.
  double read_distance(std::uint32_t node);
  void read_paths(std::vector<double>& dist, std::vector<std::int64_t>& pred);
  // The waypoint of §4.5 into `nav` (device NavMsg: waypoint, subgoal distance and bearing), from
  // the predecessors of the last plan over its first pred_n nodes. Enqueued.
  void enqueue_waypoint(cl_mem nodes, std::size_t n, std::size_t pred_n, std::uint32_t goal, std::uint32_t current, cl_mem nav);
  std::size_t graph_nodes() const { return graph_nodes_; }
  std::size_t graph_links() const { return links_.size(); }
  std::size_t single_group_limit() const { return single_group_limit_; }
  void set_single_group_limit(std::size_t n) { single_group_limit_ = n; }

 private:
  void upload_graph();

  OpenClUnit& u_;
  std::string program_;
  std::size_t wg_one_ = 256, single_group_limit_ = 16 * 256;
  std::size_t graph_nodes_ = 0, csr_nodes_ = 0;
  bool csr_dirty_ = true;
  std::vector<Link> links_;  // host mirror of the graph's links (structure and cost only)
  DeviceArray state_, out_, off_, to_, w_, d0_, p0_, d1_, p1_, flags_, info_;
};

// The scalar reference of the device relaxation: `loops` Jacobi iterations, every node moved by
// c times the mean correction of its links (computed from the previous iteration's poses).
void relax_jacobi(std::vector<Experience>& nodes, const std::vector<Link>& links, double c, int loops);

}  // namespace adequa::ratslam::opencl
#endif
