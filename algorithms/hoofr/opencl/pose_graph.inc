// Map processing's device kernels (hoofr.md §3.7), plain C over the macros of prelude.inc, in
// double (cl_khr_fp64; the block refuses a device without it). The Ceres solve itself stays on the
// host; these are the data-parallel steps around it, one work-item per keyframe or per edge. They
// repeat Eigen 3.4's arithmetic operation for operation (comments name the Eigen function), so
// that the poses equal the cpu block's bit for bit (tests/hoofr_opencl checks it).
R"POSEGRAPH(
#if HAVE_REAL64
/* Keyframe poses are CorrectedPose records (records.hpp): int32 id, int32 pad, then the 3x4 T_wc
   row-major in 12 doubles: 13 doubles a record. Ceres's parameters are 7 doubles a keyframe:
   translation (3), then the quaternion as Eigen stores it, (x, y, z, w). */

/* MatrixBase::normalized() on Quaternion::coeffs(): squaredNorm() is Eigen's vectorised
   reduction of four doubles (SSE2 or AVX: the two halves added, then the pair), that is
   (x*x + z*z) + (y*y + w*w); then each coefficient divided by its square root. */
DEVICE_FN void pg_normalise(double* q) {
  double n = (q[0] * q[0] + q[2] * q[2]) + (q[1] * q[1] + q[3] * q[3]);
  if (n > 0.0) {
    double s = sqrt(n);
    q[0] = q[0] / s;
    q[1] = q[1] / s;
    q[2] = q[2] / s;
    q[3] = q[3] / s;
  }
}

/* optimise_pose_graph's first step: t = translation, q = Quaterniond(rotation).normalized(), the
   rotation to quaternion by Eigen's quaternionbase_assign_impl<Other,3,3> (Shoemake). */
KERNEL void hoofr_pg_params(CONST_G double* rec, int n, GLOBAL double* tq) {
  int v = GID0;
  if (v >= n) return;
  CONST_G double* m = rec + 13 * v + 1;
  double q[4];
  /* trace(): Eigen's unrolled reduction of the diagonal halves it, m00 + (m11 + m22). */
  double t = m[0] + (m[5] + m[10]);
  if (t > 0.0) {
    t = sqrt(t + 1.0);
    q[3] = 0.5 * t;
    t = 0.5 / t;
    q[0] = (m[9] - m[6]) * t;
    q[1] = (m[2] - m[8]) * t;
    q[2] = (m[4] - m[1]) * t;
  } else {
    int i = 0;
    if (m[5] > m[0]) i = 1;
    if (m[10] > m[5 * i]) i = 2;
    int j = (i + 1) % 3;
    int k = (j + 1) % 3;
    t = sqrt(m[5 * i] - m[5 * j] - m[5 * k] + 1.0);
    q[i] = 0.5 * t;
    t = 0.5 / t;
    q[3] = (m[4 * k + j] - m[4 * j + k]) * t;
    q[j] = (m[4 * j + i] + m[4 * i + j]) * t;
    q[k] = (m[4 * k + i] + m[4 * i + k]) * t;
  }
  pg_normalise(q);
  GLOBAL double* o = tq + 7 * v;
  o[0] = m[3];
  o[1] = m[7];
  o[2] = m[11];
  o[3] = q[0];
  o[4] = q[1];
  o[5] = q[2];
  o[6] = q[3];
}

/* optimise_pose_graph's last step, the keyframe correction: T'_wk = (q.normalized()
   .toRotationMatrix(), t) (QuaternionBase::toRotationMatrix), written as the record of keyframe v
   (the block's output and resident state). */
KERNEL void hoofr_pg_poses(GLOBAL double* rec, int n, CONST_G double* tq) {
  int v = GID0;
  if (v >= n) return;
  CONST_G double* p = tq + 7 * v;
  double q[4];
  q[0] = p[3];
  q[1] = p[4];
  q[2] = p[5];
  q[3] = p[6];
  pg_normalise(q);
  double tx = 2.0 * q[0], ty = 2.0 * q[1], tz = 2.0 * q[2];
  double twx = tx * q[3], twy = ty * q[3], twz = tz * q[3];
  double txx = tx * q[0], txy = ty * q[0], txz = tz * q[0];
  double tyy = ty * q[1], tyz = tz * q[1], tzz = tz * q[2];
  GLOBAL double* r = rec + 13 * v;
  GLOBAL int* id = (GLOBAL int*)r;
  id[0] = v;
  id[1] = 0;
  GLOBAL double* m = r + 1;
  m[0] = 1.0 - (tyy + tzz);
  m[1] = txy - twz;
  m[2] = txz + twy;
  m[3] = p[0];
  m[4] = txy + twz;
  m[5] = 1.0 - (txx + tzz);
  m[6] = tyz - twx;
  m[7] = p[1];
  m[8] = txz - twy;
  m[9] = tyz + twx;
  m[10] = 1.0 - (txx + tyy);
  m[11] = p[2];
}

/* Quaternion product a*b (Eigen's generic quat_product), quaternions as (x, y, z, w). */
DEVICE_FN void pg_qmul(const double* a, const double* b, double* o) {
  o[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
  o[0] = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
  o[1] = a[3] * b[1] + a[1] * b[3] + a[2] * b[0] - a[0] * b[2];
  o[2] = a[3] * b[2] + a[2] * b[3] + a[0] * b[1] - a[1] * b[0];
}

/* Rotation of v by the unit quaternion q (Eigen's _transformVector):
   uv = q.vec x v; uv += uv; v + w uv + q.vec x uv. */
DEVICE_FN void pg_rotate(const double* q, const double* v, double* o) {
  double u0 = q[1] * v[2] - q[2] * v[1], u1 = q[2] * v[0] - q[0] * v[2], u2 = q[0] * v[1] - q[1] * v[0];
  u0 = u0 + u0;
  u1 = u1 + u1;
  u2 = u2 + u2;
  o[0] = v[0] + q[3] * u0 + (q[1] * u2 - q[2] * u1);
  o[1] = v[1] + q[3] * u1 + (q[2] * u0 - q[0] * u2);
  o[2] = v[2] + q[3] * u2 + (q[0] * u1 - q[1] * u0);
}

/* The residual of pose_graph.cpp's EdgeCost for every edge with the parameters tq, and its term
   rho(|r|^2) of Ceres's cost 1/2 sum rho (HuberLoss(a) on loop edges: s <= a^2 ? s :
   2 a sqrt(s) - a^2). Edges are 12 doubles: i, j, weight, loop, tz (3), qz (x, y, z, w), pad;
   the output 8 doubles an edge: the 6 residuals, rho, pad. */
KERNEL void hoofr_pg_residuals(CONST_G double* tq, CONST_G double* edges, int m, double huber, GLOBAL double* out) {
  int e = GID0;
  if (e >= m) return;
  CONST_G double* E = edges + 12 * e;
  CONST_G double* pi = tq + 7 * (int)E[0];
  CONST_G double* pj = tq + 7 * (int)E[1];
  double qic[4] = {-pi[3], -pi[4], -pi[5], pi[6]};
  double qj[4] = {pj[3], pj[4], pj[5], pj[6]};
  double qzc[4] = {-E[7], -E[8], -E[9], E[10]};
  double qij[4], dq[4];
  pg_qmul(qic, qj, qij);
  double d[3] = {pj[0] - pi[0], pj[1] - pi[1], pj[2] - pi[2]};
  double pij[3], dp[3];
  pg_rotate(qic, d, pij);
  pg_qmul(qzc, qij, dq);
  double dz[3] = {pij[0] - E[4], pij[1] - E[5], pij[2] - E[6]};
  pg_rotate(qzc, dz, dp);
  double s = sqrt(E[2]);
  double sign = dq[3] < 0.0 ? -2.0 : 2.0;
  GLOBAL double* r = out + 8 * e;
  r[0] = s * dp[0];
  r[1] = s * dp[1];
  r[2] = s * dp[2];
  r[3] = s * sign * dq[0];
  r[4] = s * sign * dq[1];
  r[5] = s * sign * dq[2];
  double sq = ((((r[0] * r[0] + r[1] * r[1]) + r[2] * r[2]) + r[3] * r[3]) + r[4] * r[4]) + r[5] * r[5];
  double b = huber * huber;
  r[6] = (E[3] != 0.0 && sq > b) ? 2.0 * huber * sqrt(sq) - b : sq;
  r[7] = 0.0;
}
#endif
)POSEGRAPH"
