// Map processing's device part (ocl_hoofr.hpp, OclPoseGraph): the keyframe poses resident on the
// device, the conversions around the host's Ceres solve, and the residuals on the device.
#ifdef ADEQUA_HAVE_OPENCL
#include <cstring>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#include "harness/util/error.hpp"

namespace adequa::hoofr::ocl {

static_assert(sizeof(CorrectedPose) == 13 * sizeof(double), "pose_graph.inc reads CorrectedPose as 13 doubles");

namespace {
constexpr std::size_t kRecord = sizeof(CorrectedPose);

CorrectedPose record(int id, const Eigen::Isometry3d& pose) {
  CorrectedPose c;
  c.id = id;
  pose_to_array(pose, c.pose);
  return c;
}
}  // namespace

OclPoseGraph::OclPoseGraph(Kernels& k) : k_(k), rec_(std::make_unique<DevBuf>()) {
  if (!k_.fp64())
    throw InputError("opencl unit " + k_.unit().id(), "a device without cl_khr_fp64", "double precision for the pose graph (map_processing)");
  reserve(64);
}

void OclPoseGraph::reserve(int n) {
  if (n <= cap_) return;
  // Doubling, with the records kept: a device-to-device copy into the larger buffer (the old
  // buffer is released after the copy completes, as OpenCL defers it).
  const int cap = std::max(n, 2 * cap_);
  auto nb = std::make_unique<DevBuf>();
  nb->ensure(k_.context(), std::size_t(cap) * kRecord);
  if (n_ > 0)
    adequa::ocl::check(clEnqueueCopyBuffer(k_.queue(), rec_->get(), nb->get(), 0, 0, std::size_t(n_) * kRecord, 0, nullptr, nullptr),
                       "clEnqueueCopyBuffer");
  rec_ = std::move(nb);
  cap_ = cap;
}

void OclPoseGraph::set_vertex(int id, const Eigen::Isometry3d& pose) {
  if (id < 0) throw InputError("map processing", "keyframe id " + std::to_string(id), "a non-negative keyframe id");
  if (id >= n_) {
    reserve(id + 1);
    std::vector<CorrectedPose> fill;
    for (int v = n_; v < id; ++v) fill.push_back(record(v, Eigen::Isometry3d::Identity()));
    if (!fill.empty()) k_.write(rec_->get(), std::size_t(n_) * kRecord, fill.size() * kRecord, fill.data());
    n_ = id + 1;
  }
  const CorrectedPose c = record(id, pose);
  k_.write(rec_->get(), std::size_t(id) * kRecord, kRecord, &c);
}

void OclPoseGraph::to_params() {
  tq_.ensure(k_.context(), std::size_t(n_) * 7 * sizeof(double));
  cl_kernel k = k_.get("hoofr_pg_params");
  adequa::ocl::set_args(k, rec_->get(), cl_int(n_), tq_.get());
  k_.launch("pg_params", k, std::size_t(n_));
}

PoseGraphSummary OclPoseGraph::optimise(const PoseGraphOptions& o) {
  if (n_ == 0) {
    std::vector<Eigen::Vector3d> t;
    std::vector<Eigen::Quaterniond> q;
    return solve_pose_graph(t, q, edges_, o);  // no edges, or InputError for an edge
  }
  to_params();
  std::vector<double> tq(std::size_t(n_) * 7);
  k_.read(tq_.get(), 0, tq.size() * sizeof(double), tq.data());
  std::vector<Eigen::Vector3d> t(static_cast<std::size_t>(n_));
  std::vector<Eigen::Quaterniond> q(static_cast<std::size_t>(n_));
  for (std::size_t v = 0; v < t.size(); ++v) {
    const double* p = tq.data() + 7 * v;
    t[v] = Eigen::Vector3d(p[0], p[1], p[2]);
    q[v].coeffs() << p[3], p[4], p[5], p[6];
  }
  // The Ceres solve, on the host (see the class comment).
  const PoseGraphSummary s = solve_pose_graph(t, q, edges_, o);
  if (s.message == "no edges") return s;  // as optimise_pose_graph: poses untouched
  for (std::size_t v = 0; v < t.size(); ++v) {
    double* p = tq.data() + 7 * v;
    for (int c = 0; c < 3; ++c) p[c] = t[v][c];
    for (int c = 0; c < 4; ++c) p[3 + c] = q[v].coeffs()[c];
  }
  k_.write(tq_.get(), 0, tq.size() * sizeof(double), tq.data());
  cl_kernel k = k_.get("hoofr_pg_poses");
  adequa::ocl::set_args(k, rec_->get(), cl_int(n_), tq_.get());
  k_.launch("pg_poses", k, std::size_t(n_));
  return s;
}

std::vector<CorrectedPose> OclPoseGraph::read_records() {
  std::vector<CorrectedPose> out(static_cast<std::size_t>(n_));
  if (n_) k_.read(rec_->get(), 0, out.size() * kRecord, out.data());
  return out;
}

double OclPoseGraph::residuals(const PoseGraphOptions& o, std::vector<double>* per_edge) {
  if (edges_.empty() || n_ == 0) {
    if (per_edge) per_edge->clear();
    return 0.0;
  }
  std::vector<double> e(edges_.size() * 12, 0.0);
  for (std::size_t i = 0; i < edges_.size(); ++i) {
    const PoseGraphEdge& g = edges_[i];
    if (g.i < 0 || g.j < 0 || g.i >= n_ || g.j >= n_)
      throw InputError("pose graph", "edge " + std::to_string(g.i) + "->" + std::to_string(g.j), "vertices in [0, " + std::to_string(n_) + ")");
    double* p = e.data() + 12 * i;
    // The measurement as EdgeCost holds it: translation and normalised quaternion (host Eigen).
    const Eigen::Quaterniond qz = Eigen::Quaterniond(g.z.rotation()).normalized();
    p[0] = g.i;
    p[1] = g.j;
    p[2] = g.weight;
    p[3] = g.loop ? 1.0 : 0.0;
    for (int c = 0; c < 3; ++c) p[4 + c] = g.z.translation()[c];
    for (int c = 0; c < 4; ++c) p[7 + c] = qz.coeffs()[c];
  }
  to_params();
  edges_dev_.ensure(k_.context(), e.size() * sizeof(double));
  k_.write(edges_dev_.get(), 0, e.size() * sizeof(double), e.data());
  res_.ensure(k_.context(), edges_.size() * 8 * sizeof(double));
  cl_kernel k = k_.get("hoofr_pg_residuals");
  adequa::ocl::set_args(k, tq_.get(), edges_dev_.get(), cl_int(edges_.size()), double(o.huber), res_.get());
  k_.launch("pg_residuals", k, edges_.size());
  std::vector<double> r(edges_.size() * 8);
  k_.read(res_.get(), 0, r.size() * sizeof(double), r.data());
  double cost = 0;
  for (std::size_t i = 0; i < edges_.size(); ++i) cost += r[8 * i + 6];
  if (per_edge) *per_edge = std::move(r);
  return 0.5 * cost;
}

void warm_up_pose_graph(Kernels& k) {
  // A three-keyframe triangle with a loop edge: each kernel runs once (lazy work-group
  // compilation paid here, before the first timed frame).
  OclPoseGraph g(k);
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = a, c = a;
  b.translation() = Eigen::Vector3d(1, 0, 0);
  c.translation() = Eigen::Vector3d(1, 0, 1);
  c.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  g.set_vertex(0, a);
  g.set_vertex(1, b);
  g.set_vertex(2, c);
  g.add_edge({0, 1, a.inverse() * b, 1.0, false});
  g.add_edge({1, 2, b.inverse() * c, 1.0, false});
  g.add_edge({0, 2, a.inverse() * c, 1.0, true});
  g.residuals(PoseGraphOptions{});
  g.optimise(PoseGraphOptions{});
  k.collect();
}

}  // namespace adequa::hoofr::ocl
#endif
