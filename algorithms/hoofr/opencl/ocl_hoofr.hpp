#pragma once
// HOOFR-SLAM on an `opencl` unit (issue 8): device kernels for extraction, stereo and Hamming
// matching, vocabulary words and the pose graph's conversions and residuals, the host code that
// drives them, and the opencl blocks of the graph. Kernels repeat the scalar code's arithmetic, so every mapping computes the same thing.
#ifdef ADEQUA_HAVE_OPENCL
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/matching.hpp"
#include "algorithms/hoofr/pose_graph.hpp"
#include "algorithms/hoofr/records.hpp"
#include "algorithms/hoofr/tracker.hpp"
#include "algorithms/hoofr/vocabulary.hpp"
#include "harness/exec/block.hpp"
#include "harness/units/opencl.hpp"

namespace adequa::hoofr {
struct HoofrOptions;
}

namespace adequa::hoofr::ocl {

// The full program text: prelude.inc (macros) then kernels.inc.
const std::string& kernel_source();

// A growable device buffer (contents are not kept on growth).
class DevBuf {
 public:
  DevBuf() = default;
  ~DevBuf();
  DevBuf(const DevBuf&) = delete;
  DevBuf& operator=(const DevBuf&) = delete;
  void ensure(cl_context ctx, std::size_t bytes);
  cl_mem get() const { return mem_; }
  std::size_t capacity() const { return cap_; }

 private:
  cl_mem mem_ = nullptr;
  std::size_t cap_ = 0;
};

// The "hoofr" program on one unit, built once per unit (the unit records the build time) and
// its kernels. Every launch keeps its profiling event: collect() waits for the queue and returns
// the device time per kernel name. With sync_each, each launch is waited for and its host wall
// time recorded too (the benchmark's per-kernel figures).
class Kernels {
 public:
  explicit Kernels(adequa::ocl::OpenClUnit& unit);
  ~Kernels();
  cl_kernel get(const char* name);
  adequa::ocl::OpenClUnit& unit() { return unit_; }
  cl_context context() { return unit_.context(); }
  cl_command_queue queue() { return unit_.queue(); }
  bool fp64() const { return fp64_; }
  void launch(const char* name, cl_kernel k, std::size_t gx, std::size_t gy = 0);
  struct Times {
    std::map<std::string, std::int64_t> device_ns, wall_ns;
    std::map<std::string, int> launches;
    std::int64_t total_device_ns = 0;
  };
  // Waits for the queue; device (and wall) time of the launches since the last call.
  Times collect();
  bool sync_each = false;

  // Blocking transfers, counted in the block's wall time.
  void write(cl_mem m, std::size_t offset, std::size_t bytes, const void* src);
  void read(cl_mem m, std::size_t offset, std::size_t bytes, void* dst);
  void fill_zero(cl_mem m, std::size_t offset, std::size_t bytes);

 private:
  adequa::ocl::OpenClUnit& unit_;
  bool fp64_ = false;
  std::vector<std::pair<std::string, cl_event>> pending_;
  Times wall_;
};

// The HOOFR extractor on the device, keypoint for keypoint and bit for bit the same as
// HoofrExtractor (tests/hoofr_opencl). On the device: pyramid, FAST + non-maximum suppression,
// Hessian score, integral image, orientation and descriptor. On the host: the two cuts (a sort of
// the few thousand FAST survivors by the total order of hoofr.md §2.9, or the bucketing), the
// pattern-border filter, and the 16-byte header of the output record.
class OclExtractor {
 public:
  OclExtractor(Kernels& k, ExtractorOptions opts, std::vector<int> pairs);
  // The image (8-bit, w x h, row-major, at byte `offset` of `image`) on the device; writes the
  // feature record of features.hpp into `out` and returns its keypoint count. alloc(bytes) is
  // called once the count is known and must return a device buffer of at least `bytes`
  // (bytes >= feature_bytes(count)).
  std::size_t extract(cl_mem image, std::size_t offset, int w, int h, const std::function<cl_mem(std::size_t)>& alloc);
  // Host convenience for tests and benchmarks: upload, extract, read back.
  FeatureSet extract(const cv::Mat& image);
  // The pyramid as the device built it (tests).
  std::vector<cv::Mat> pyramid(const cv::Mat& image);
  const HoofrExtractor& reference() const { return ref_; }

 private:
  void build_tables(int w, int h);
  void run_pyramid(cl_mem image, std::size_t offset);
  Kernels& k_;
  ExtractorOptions opts_;
  HoofrExtractor ref_;  // pattern, border rule, options: shared with the scalar extractor
  int tw_ = -1, th_ = -1;
  std::vector<cv::Size> sizes_;
  std::vector<std::size_t> level_off_, score_off_, tab_off_, cand_off_, cand_cap_;
  DevBuf pyr_, score_, tab_, cand_, count_, pts_, resp_, corners_, integral_, pattern_, orient_w_, orient_ab_, pair_ab_, taps_,
      upload_;
};

// Matching on the device (hoofr.md §2.7, §3.5), the same matches in the same order as
// matching.hpp's functions.
class OclMatcher {
 public:
  explicit OclMatcher(Kernels& k) : k_(k) {}
  // Feature records (features.hpp layout) on the device; images (w x h at byte offsets) for the
  // sub-pixel step, or nullptr.
  std::vector<StereoMatch> stereo(cl_mem left, int nl, cl_mem right, int nr, cl_mem limg, std::size_t loff, cl_mem rimg,
                                  std::size_t roff, int w, int h, double fx, const StereoOptions& o);
  // Train descriptors on the device as 8-word rows starting at word `t_off` of `train`.
  std::vector<Match> bruteforce(const std::vector<Descriptor>& query, cl_mem train, std::size_t t_off, int nt, const MatchOptions& o);
  std::vector<Match> bruteforce(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train, const MatchOptions& o);
  // match_grid with the train features' descriptors on the device (train_desc at word t_off).
  std::vector<Match> grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions, const FeatureSet& train,
                          cl_mem train_desc, std::size_t t_off, int cell, const MatchOptions& o);
  std::vector<Match> grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions, const FeatureSet& train,
                          int cell, const MatchOptions& o);

 private:
  std::vector<int> best2(const std::vector<Descriptor>& query, cl_mem train, std::size_t t_off, int nt);
  Kernels& k_;
  DevBuf q_, t_, out_, pos_, cells_, idx_, disp_, band_, rp_, dummy_;
};

// Vocabulary words on the device: the tree (read from the vocabulary file, whose layout
// vocabulary.cpp documents) stays resident; transform() gives Vocabulary::transform's vector.
class OclVocabulary {
 public:
  OclVocabulary(Kernels& k, const Vocabulary& voc, const std::filesystem::path& file);
  std::vector<std::uint32_t> words(const std::vector<Descriptor>& d);
  BowVector transform(const std::vector<Descriptor>& d);

 private:
  Kernels& k_;
  const Vocabulary& voc_;
  DevBuf nodes_, d_, out_;
};

// Map processing's device part (hoofr.md §3.7). The keyframe poses stay on the device between
// frames as CorrectedPose records, which are also the block's output. After a loop the device
// turns them into Ceres's parameters (translation, unit quaternion), the host runs the Ceres
// solve (solve_pose_graph: a sequential sparse Levenberg-Marquardt, kept on the host as the
// founding paper kept all of Map processing on the CPU), and the device turns the solution back
// into corrected keyframe poses. Both conversions repeat Eigen's arithmetic (pose_graph.inc), so
// the poses equal optimise_pose_graph's bit for bit. residuals() evaluates every edge's residual
// and Ceres's cost on the device (tests and benchmark compare it with Ceres's own figures).
// Map points are not held here: they follow their keyframe's corrected pose in Mapping
// (Tracker::apply_correction), which receives these records.
class OclPoseGraph {
 public:
  explicit OclPoseGraph(Kernels& k);
  // Vertex `id` gets `pose`; vertices below id that were never set get the identity (as the cpu
  // block's resize does).
  void set_vertex(int id, const Eigen::Isometry3d& pose);
  void add_edge(const PoseGraphEdge& e) { edges_.push_back(e); }
  int vertices() const { return n_; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  // Device -> (t, q) -> host Ceres -> device corrected poses. InputError for an edge naming a
  // missing vertex (as optimise_pose_graph).
  PoseGraphSummary optimise(const PoseGraphOptions& o);
  // The n vertex records on the device (n * sizeof(CorrectedPose) bytes).
  cl_mem records() const { return rec_->get(); }
  std::vector<CorrectedPose> read_records();
  // Per edge the 6 residuals of edge_residual (times sqrt(weight)) and rho(|r|^2); returns
  // Ceres's cost 1/2 sum rho with the current poses.
  double residuals(const PoseGraphOptions& o, std::vector<double>* per_edge = nullptr);

 private:
  void reserve(int n);
  void to_params();
  Kernels& k_;
  int n_ = 0, cap_ = 0;
  std::vector<PoseGraphEdge> edges_;
  std::unique_ptr<DevBuf> rec_;  // replaced (contents copied) when it grows
  DevBuf tq_, edges_dev_, res_;
};
// Runs the pose-graph kernels once (a three-keyframe loop), before the first timed frame.
void warm_up_pose_graph(Kernels& k);

// Runs each kernel once on small inputs so that the runtime's lazy compilation happens before
// the first timed frame (hoofr.md §7).
void warm_up(Kernels& k, const ExtractorOptions& eo, const std::vector<int>& pairs);

// What the opencl blocks need from HoofrSlam.
struct OclConfig {
  const HoofrOptions* options = nullptr;
  Camera camera;
  std::vector<int> pairs;
  std::shared_ptr<const Vocabulary> vocabulary;  // null: no loop detection
  std::filesystem::path vocabulary_file;
};
// The opencl implementation of extract_left/right, mapping, loop_detection or map_processing;
// nullptr for other blocks.
std::unique_ptr<BlockImpl> make_block(const BlockSpec& spec, const OclConfig& cfg);

}  // namespace adequa::hoofr::ocl
#endif
