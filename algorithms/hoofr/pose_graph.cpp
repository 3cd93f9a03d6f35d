#include "algorithms/hoofr/pose_graph.hpp"

#include <stdexcept>

#include <ceres/ceres.h>

#include "harness/util/error.hpp"

namespace adequa::hoofr {

namespace {
struct EdgeCost {
  Eigen::Vector3d tz;
  Eigen::Quaterniond qz;
  double w;
  template <class T>
  bool operator()(const T* ti, const T* qi, const T* tj, const T* qj, T* res) const {
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> pi(ti), pj(tj);
    Eigen::Map<const Eigen::Quaternion<T>> Qi(qi), Qj(qj);
    // T_i^-1 T_j = (Qi^-1 Qj, Qi^-1 (pj - pi)); compare with Z.
    const Eigen::Quaternion<T> qij = Qi.conjugate() * Qj;
    const Eigen::Matrix<T, 3, 1> pij = Qi.conjugate() * (pj - pi);
    const Eigen::Quaternion<T> dq = qz.template cast<T>().conjugate() * qij;
    const Eigen::Matrix<T, 3, 1> dp = qz.template cast<T>().conjugate() * (pij - tz.template cast<T>());
    const T s = T(std::sqrt(w));
    for (int k = 0; k < 3; ++k) res[k] = s * dp[k];
    // The sign of w keeps the residual continuous across the q / -q ambiguity.
    const T sign = dq.w() < T(0) ? T(-2) : T(2);
    res[3] = s * sign * dq.x();
    res[4] = s * sign * dq.y();
    res[5] = s * sign * dq.z();
    return true;
  }
};
}  // namespace

Eigen::Matrix<double, 6, 1> edge_residual(const Eigen::Isometry3d& ti, const Eigen::Isometry3d& tj, const Eigen::Isometry3d& z) {
  EdgeCost c{z.translation(), Eigen::Quaterniond(z.rotation()), 1.0};
  Eigen::Quaterniond qi(ti.rotation()), qj(tj.rotation());
  Eigen::Vector3d pi = ti.translation(), pj = tj.translation();
  Eigen::Matrix<double, 6, 1> r;
  c(pi.data(), qi.coeffs().data(), pj.data(), qj.coeffs().data(), r.data());
  return r;
}

PoseGraphSummary optimise_pose_graph(std::vector<Eigen::Isometry3d>& poses, const std::vector<PoseGraphEdge>& edges,
                                     const PoseGraphOptions& opts) {
  std::vector<Eigen::Vector3d> t(poses.size());
  std::vector<Eigen::Quaterniond> q(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    t[i] = poses[i].translation();
    q[i] = Eigen::Quaterniond(poses[i].rotation()).normalized();
  }
  const PoseGraphSummary out = solve_pose_graph(t, q, edges, opts);
  if (out.message == "no edges") return out;  // poses untouched
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] = Eigen::Isometry3d::Identity();
    poses[i].linear() = q[i].normalized().toRotationMatrix();
    poses[i].translation() = t[i];
  }
  return out;
}

PoseGraphSummary solve_pose_graph(std::vector<Eigen::Vector3d>& t, std::vector<Eigen::Quaterniond>& q, const std::vector<PoseGraphEdge>& edges,
                                  const PoseGraphOptions& opts) {
  PoseGraphSummary out;
  if (t.size() != q.size()) throw std::logic_error("solve_pose_graph: translations and quaternions differ in number");
  const int n = int(t.size());
  ceres::Problem problem;
  for (const PoseGraphEdge& e : edges) {
    if (e.i < 0 || e.j < 0 || e.i >= n || e.j >= n)
      throw InputError("pose graph", "edge " + std::to_string(e.i) + "->" + std::to_string(e.j), "vertices in [0, " + std::to_string(n) + ")");
    auto* cost = new ceres::AutoDiffCostFunction<EdgeCost, 6, 3, 4, 3, 4>(
        new EdgeCost{e.z.translation(), Eigen::Quaterniond(e.z.rotation()).normalized(), e.weight});
    ceres::LossFunction* loss = e.loop ? new ceres::HuberLoss(opts.huber) : nullptr;
    problem.AddResidualBlock(cost, loss, t[std::size_t(e.i)].data(), q[std::size_t(e.i)].coeffs().data(), t[std::size_t(e.j)].data(),
                             q[std::size_t(e.j)].coeffs().data());
  }
  for (std::size_t i = 0; i < q.size(); ++i)
    if (problem.HasParameterBlock(q[i].coeffs().data())) problem.SetManifold(q[i].coeffs().data(), new ceres::EigenQuaternionManifold);
  if (n > 0 && problem.HasParameterBlock(t[0].data())) {
    problem.SetParameterBlockConstant(t[0].data());
    problem.SetParameterBlockConstant(q[0].coeffs().data());
  }
  if (problem.NumResidualBlocks() == 0) {
    out.message = "no edges";
    out.converged = true;
    return out;
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = opts.max_iterations;
  so.num_threads = 1;  // a fixed reduction order: results do not depend on the mapping (§3.8)
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem, &sum);
  out.initial_cost = sum.initial_cost;
  out.final_cost = sum.final_cost;
  out.iterations = int(sum.iterations.size());
  out.converged = sum.termination_type == ceres::CONVERGENCE;
  out.message = sum.message;
  return out;
}

}  // namespace adequa::hoofr
