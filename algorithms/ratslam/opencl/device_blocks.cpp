// Host side of RatSLAM's device engines (device_blocks.hpp): buffers, launches, and the few steps
// that stay on the host thread of the opencl unit.
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/ratslam/opencl/device_blocks.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numbers>

#include "algorithms/ratslam/opencl/kernels.hpp"
#include "algorithms/ratslam/opencl/kernels_common.hpp"
#include "harness/util/error.hpp"

namespace adequa::ratslam::opencl {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr std::size_t kCellGroup = 64;  // work-group size of the one-item-per-cell kernels
inline int wrap(int i, int n) { return ((i % n) + n) % n; }
std::size_t round_up(std::size_t n, std::size_t m) { return (n + m - 1) / m * m; }
using adequa::ocl::check;
using adequa::ocl::set_args;

static_assert(sizeof(ImageHeader) == 24 && sizeof(ViewMatchMsg) == 32 && sizeof(InjectMsg) == 48 && sizeof(CentreMsg) == 24,
              "the kernels read these messages at fixed offsets");
static_assert(sizeof(Experience) == 40 && sizeof(Link) == 40, "the relaxation kernels read 5 words per node and link");

std::string source(const char* body) { return std::string(ocl_kernels::kOpenClPrelude) + body; }
std::string source(const char* helpers, const char* body) { return std::string(ocl_kernels::kOpenClPrelude) + helpers + body; }
std::string pc_options(const PoseCellParams& p, std::size_t wg) { return fmt::format("-D N={} -D NT={} -D WG_ONE={}", p.dim_xy, p.dim_th, wg); }
std::string pc_program(const PoseCellParams& p, std::size_t wg) { return "ratslam.pose_cells " + pc_options(p, wg); }
}  // namespace

DeviceArray::~DeviceArray() {
  if (m_) clReleaseMemObject(m_);
}

void DeviceArray::reserve(OpenClUnit& u, std::size_t bytes) {
  bytes = std::max<std::size_t>(bytes, 4);
  if (m_ && cap_ >= bytes) return;
  const std::size_t cap = std::max(bytes, cap_ * 2);
  cl_int err;
  cl_mem m = clCreateBuffer(u.context(), CL_MEM_READ_WRITE, cap, nullptr, &err);
  check(err, "clCreateBuffer");
  const unsigned char zero = 0;
  check(clEnqueueFillBuffer(u.queue(), m, &zero, 1, 0, cap, 0, nullptr, nullptr), "clEnqueueFillBuffer");
  if (m_) {
    check(clEnqueueCopyBuffer(u.queue(), m_, m, 0, 0, cap_, 0, nullptr, nullptr), "clEnqueueCopyBuffer");
    check(clFinish(u.queue()), "clFinish");
    clReleaseMemObject(m_);
  }
  m_ = m;
  cap_ = cap;
}

void require_fp64(OpenClUnit& u) {
  cl_device_fp_config fp = 0;
  clGetDeviceInfo(u.device().id(), CL_DEVICE_DOUBLE_FP_CONFIG, sizeof fp, &fp, nullptr);
  if (fp == 0)
    throw InputError("unit " + u.id(), "device \"" + u.device().info().device_name + "\" without double precision (cl_khr_fp64)",
                     "an OpenCL device with cl_khr_fp64 for RatSLAM's opencl blocks (or map them to cpu)");
}

std::size_t group_size(OpenClUnit& u, std::size_t wanted) {
  std::size_t max = std::max<std::size_t>(1, u.device().info().max_work_group);
  std::size_t g = 1;
  while (g * 2 <= std::min(wanted, max)) g *= 2;
  return g;
}

void read_bytes(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, void* dst) {
  check(clEnqueueReadBuffer(u.queue(), m, CL_TRUE, offset, bytes, dst, 0, nullptr, nullptr), "clEnqueueReadBuffer");
}
void write_bytes(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, const void* src) {
  check(clEnqueueWriteBuffer(u.queue(), m, CL_TRUE, offset, bytes, src, 0, nullptr, nullptr), "clEnqueueWriteBuffer");
}

void read_later(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, void* dst) {
  check(clEnqueueReadBuffer(u.queue(), m, CL_FALSE, offset, bytes, dst, 0, nullptr, nullptr), "clEnqueueReadBuffer");
}
void write_later(OpenClUnit& u, cl_mem m, std::size_t offset, std::size_t bytes, const void* src) {
  check(clEnqueueWriteBuffer(u.queue(), m, CL_FALSE, offset, bytes, src, 0, nullptr, nullptr), "clEnqueueWriteBuffer");
}

// ---------------------------------------------------------------------------------------------
// FB1

LocalViewDevice::LocalViewDevice(OpenClUnit& u, const LocalViewParams& p, Behaviour b) : u_(u), p_(p), b_(b) {
  require_fp64(u);
  const int X = p.template_x, Y = p.template_y;
  nshift_ = p.panoramic ? (X + p.step_match - 1) / p.step_match : 2 * p.shift_match / p.step_match + 1;
  wg_one_ = group_size(u);
  wg_cmp_ = group_size(u, 64);
  const int cw = p.panoramic ? X : X - 2 * p.shift_match;
  const std::string opts = fmt::format("-D TX={} -D TY={} -D PANO={} -D CCW={} -D NSHIFT={} -D STEP={} -D SHIFT={} -D CW={} -D WG_CMP={} -D WG_ONE={}",
                                       X, Y, p.panoramic ? 1 : 0, b.ccw_panorama_heading() ? 1 : 0, nshift_, p.step_match, p.shift_match, cw,
                                       wg_cmp_, wg_one_);
  program_ = "ratslam.local_view " + opts;
  u.program(program_, source(ocl_kernels::kLocalView), opts);
  const std::size_t n = std::size_t(X) * Y;
  v_.reserve(u, n * 8);
  v2_.reserve(u, n * 8);
  view_.reserve(u, n * 4);
  stats_.reserve(u, 8);
  store_.reserve(u, 64 * n * 4);
  means_.reserve(u, 64 * 4);
  best_sum_.reserve(u, 64 * 4);
  best_off_.reserve(u, 64 * 4);
}

void LocalViewDevice::enqueue_preprocess(cl_mem image) {
  cl_kernel k = u_.kernel(program_, "lv_preprocess");
  cl_mem v = v_.mem(), v2 = v2_.mem(), view = view_.mem(), stats = stats_.mem();
  const cl_int flat = b_.flat_patch_is_one() ? 1 : 0;
  set_args(k, image, v, v2, view, stats, cl_int(p_.crop_x_min), cl_int(p_.crop_x_max), cl_int(p_.crop_y_min), cl_int(p_.crop_y_max),
           cl_double(p_.global_normalisation), cl_int(p_.patch_normalise), cl_double(p_.min_patch_std), flat);
  u_.enqueue(k, wg_one_, wg_one_);
}

void LocalViewDevice::enqueue_compare() {
  const std::size_t n = std::size_t(p_.template_x) * p_.template_y;
  // Room for this frame's template, if it is learnt (lv_select appends on the device).
  store_.reserve(u_, (count_ + 1) * n * 4);
  means_.reserve(u_, (count_ + 1) * 4);
  best_sum_.reserve(u_, (count_ + 1) * 4);
  best_off_.reserve(u_, (count_ + 1) * 4);
  if (count_ == 0) return;
  cl_kernel k = u_.kernel(program_, "lv_compare");
  cl_mem view = view_.mem(), store = store_.mem(), means = means_.mem(), stats = stats_.mem(), bs = best_sum_.mem(),
         bo = best_off_.mem();
  set_args(k, view, store, means, stats, bs, bo, cl_double(p_.match_threshold + 0.005));  // §2.2 prefilter slack
  u_.enqueue(k, count_ * wg_cmp_, wg_cmp_);
}

void LocalViewDevice::enqueue_select(cl_mem match) {
  cl_kernel k = u_.kernel(program_, "lv_select");
  cl_mem bs = best_sum_.mem(), bo = best_off_.mem(), view = view_.mem(), stats = stats_.mem(), store = store_.mem(),
         means = means_.mem();
  const double area = p_.panoramic ? double(p_.template_x) * p_.template_y : double(p_.template_x - 2 * p_.shift_match) * p_.template_y;
  set_args(k, bs, bo, cl_int(count_), view, stats, store, means, match, cl_double(p_.match_threshold), cl_double(area));
  u_.enqueue(k, wg_one_, wg_one_);
}

ViewMatchMsg LocalViewDevice::read_match(cl_mem match) {
  ViewMatchMsg m;
  read_bytes(u_, match, 0, sizeof m, &m);
  count_ = m.templates;
  return m;
}

ViewMatchMsg LocalViewDevice::process(cl_mem image, cl_mem match) {
  enqueue_preprocess(image);
  enqueue_compare();
  enqueue_select(match);
  return read_match(match);
}

std::vector<float> LocalViewDevice::read_view() {
  std::vector<float> v(std::size_t(p_.template_x) * p_.template_y);
  read_bytes(u_, view_.mem(), 0, v.size() * 4, v.data());
  return v;
}
double LocalViewDevice::read_mean() {
  double m = 0;
  read_bytes(u_, stats_.mem(), 0, 8, &m);
  return m;
}
std::vector<float> LocalViewDevice::read_store() {
  std::vector<float> v(count_ * std::size_t(p_.template_x) * p_.template_y);
  if (!v.empty()) read_bytes(u_, store_.mem(), 0, v.size() * 4, v.data());
  return v;
}

void LocalViewDevice::load_store(const std::vector<float>& pixels, const std::vector<float>& means) {
  const std::size_t n = std::size_t(p_.template_x) * p_.template_y;
  if (pixels.size() != means.size() * n) throw std::logic_error("local view: store of the wrong size");
  count_ = means.size();
  store_.reserve(u_, (count_ + 1) * n * 4);
  means_.reserve(u_, (count_ + 1) * 4);
  if (count_) {
    write_bytes(u_, store_.mem(), 0, pixels.size() * 4, pixels.data());
    write_bytes(u_, means_.mem(), 0, means.size() * 4, means.data());
  }
}

// ---------------------------------------------------------------------------------------------
// FB2

ViewCellsDevice::ViewCellsDevice(OpenClUnit& u, const PoseCellParams& p, Behaviour b) : u_(u), p_(p), b_(b) {
  require_fp64(u);
  u.program("ratslam.view_cells", source(ocl_kernels::kViewCells));
  for (DeviceArray* a : {&x_, &y_, &th_, &decay_}) a->reserve(u, 64 * 8);
  state_.reserve(u, 24);  // zero: no records, current_vt = prev_vt = 0, vt_delta_pc_th = 0
}

void ViewCellsDevice::process(cl_mem match, cl_mem centre, cl_mem inject) {
  for (DeviceArray* a : {&x_, &y_, &th_, &decay_}) a->reserve(u_, (count_ + 1) * 8);
  cl_kernel ev = u_.kernel("ratslam.view_cells", "vc_event");
  const cl_int has_centre = centre ? 1 : 0;
  cl_mem c = centre ? centre : state_.mem();  // any valid buffer; unread without a centre
  cl_mem x = x_.mem(), y = y_.mem(), th = th_.mem(), d = decay_.mem(), st = state_.mem();
  const double half_xy = double(p_.dim_xy / 2), half_th = double(p_.dim_th / 2);  // the initial centre (§3.1)
  set_args(ev, match, c, has_centre, cl_double(half_xy), cl_double(half_xy), cl_double(half_th), x, y, th, d, st, inject,
           cl_double(p_.vt_active_decay), cl_double(p_.vt_inject_energy), cl_int(p_.dim_xy), cl_int(p_.dim_th),
           cl_int(b_.newest_wrap()), cl_int(b_.stale_rotation()), cl_int(b_.truncate_injection()));
  u_.enqueue(ev, 1, 1);
  cl_kernel dk = u_.kernel("ratslam.view_cells", "vc_decay");
  set_args(dk, d, st, cl_double(p_.vt_active_decay), cl_double(p_.vt_restore));
  u_.enqueue(dk, round_up(count_ + 1, kCellGroup), kCellGroup);
  InjectMsg m;
  read_bytes(u_, inject, 0, sizeof m, &m);
  count_ = m.vt_count;
}

std::vector<double> ViewCellsDevice::read_decay() {
  std::vector<double> v(count_);
  if (!v.empty()) read_bytes(u_, decay_.mem(), 0, v.size() * 8, v.data());
  return v;
}

// ---------------------------------------------------------------------------------------------
// FB3

TranslationPlan plan_translation(const PoseCellParams& p, Behaviour b, double v) {
  // The same arithmetic as PoseCellNetwork::translate (pose_cells.cpp), so the weights are the
  // cpu block's bits.
  TranslationPlan plan;
  const int NT = p.dim_th;
  double vc = v / p.cell_x_size;
  double extra = 0;
  if (vc < 0) {  // §3.4.5: backwards motion is forwards motion turned by π
    vc = -vc;
    extra = kPi;
  }
  if (vc == 0) return plan;
  int steps = 1;
  if (vc > 1) {
    warn_once("pc_cell_x_size",
              fmt::format("pc_cell_x_size: odometry moved {:.3g} pose cells in one step (more than 1; {})", vc,
                          b.single_step_translation() ? "the reference under-counts such motion, reproduced by --compat openratslam"
                                                      : "split into sub-steps of at most one cell"));
    if (!b.single_step_translation()) steps = int(std::ceil(vc));
  }
  plan.steps = steps;
  const double vs = vc / steps;
  plan.weights.resize(std::size_t(NT) * 4);
  plan.shifts.resize(std::size_t(NT) * 3);
  for (int k = 0; k < NT; ++k) {
    double phi = k * (2 * kPi / NT) + extra;
    if (phi >= 2 * kPi) phi -= 2 * kPi;
    const int q = int(std::floor(2 * phi / kPi)) & 3;
    const double r = phi - q * (kPi / 2);
    const double a = vs * std::cos(r), bb = vs * std::sin(r);
    double di = 0, dj = 0;
    switch (q) {
      case 0: di = bb, dj = a; break;
      case 1: di = a, dj = -bb; break;
      case 2: di = -bb, dj = -a; break;
      default: di = -a, dj = bb; break;
    }
    const double wa = std::fabs(di), wb = std::fabs(dj);
    float* w = plan.weights.data() + 4 * k;
    w[0] = float((1 - wa) * (1 - wb));
    w[1] = float(wa * (1 - wb));
    w[2] = float((1 - wa) * wb);
    w[3] = float(wa * wb);
    plan.shifts[std::size_t(3 * k)] = di >= 0 ? 1 : -1;
    plan.shifts[std::size_t(3 * k + 1)] = dj >= 0 ? 1 : -1;
    plan.shifts[std::size_t(3 * k + 2)] = b.corner_leak() ? leak_corner(q, p.dim_xy) : -1;
  }
  return plan;
}

PoseCellsDevice::PoseCellsDevice(OpenClUnit& u, const PoseCellParams& p, Behaviour b) : u_(u), p_(p), b_(b) {
  require_fp64(u);
  wg_one_ = group_size(u);
  u.program(pc_program(p, wg_one_), source(ocl_kernels::kPoseCells), pc_options(p, wg_one_));
  // The initial activity and the 1-D kernels come from the scalar network.
  PoseCellNetwork ref(p, b);
  cells_ = ref.cells();
  for (DeviceArray* a : {&P_, &t1_, &a_, &q_, &c_}) a->reserve(u, cells_ * 4);
  we_.reserve(u, ref.kernel_e().size() * 4);
  wi_.reserve(u, ref.kernel_i().size() * 4);
  write_bytes(u, we_.mem(), 0, ref.kernel_e().size() * 4, ref.kernel_e().data());
  write_bytes(u, wi_.mem(), 0, ref.kernel_i().size() * 4, ref.kernel_i().data());
  write_bytes(u, P_.mem(), 0, cells_ * 4, ref.activity().data());
  sums_.reserve(u, std::size_t(p.dim_th) * 8);
  inv_.reserve(u, 4);
  stats_.reserve(u, 25 * 8);
  tw_.reserve(u, std::size_t(p.dim_th) * 16);
  ts_.reserve(u, std::size_t(p.dim_th) * 12);
  centre_ = ref.centre();
}

void PoseCellsDevice::enqueue_inject(cl_mem inject) {
  cl_kernel k = u_.kernel(pc_program(p_, wg_one_), "pc_inject");
  cl_mem P = P_.mem();
  set_args(k, P, inject);
  u_.enqueue(k, 1, 1);
}

void PoseCellsDevice::enqueue_attractor() {
  const std::string prog = pc_program(p_, wg_one_);
  const std::size_t g = round_up(cells_, kCellGroup);
  const cl_int re = cl_int(p_.w_e_dim / 2), ri = cl_int(p_.w_i_dim / 2);
  cl_mem P = P_.mem(), T = t1_.mem(), A = a_.mem(), Q = q_.mem(), C = c_.mem(), we = we_.mem(), wi = wi_.mem();
  auto conv = [&](const char* name, cl_mem in, cl_mem out, cl_mem w, cl_int r) {
    cl_kernel k = u_.kernel(prog, name);
    set_args(k, in, out, w, r);
    u_.enqueue(k, g, kCellGroup);
  };
  // Q = P ⊛ W_E (x, y, θ), C = Q ⊛ W_I along x and y; then P = max(Q − C ⊛_θ W_I − g, 0).
  conv("pc_conv_x", P, T, we, re);
  conv("pc_conv_y", T, A, we, re);
  conv("pc_conv_th", A, Q, we, re);
  conv("pc_conv_x", Q, T, wi, ri);
  conv("pc_conv_y", T, C, wi, ri);
  cl_kernel inh = u_.kernel(prog, "pc_inhibit");
  set_args(inh, P, Q, C, wi, ri, cl_float(float(p_.global_inhib)));
  u_.enqueue(inh, g, kCellGroup);
  cl_mem sums = sums_.mem(), inv = inv_.mem(), stats = stats_.mem();
  cl_kernel ls = u_.kernel(prog, "pc_layer_sum");
  set_args(ls, P, sums);
  u_.enqueue(ls, std::size_t(p_.dim_th) * wg_one_, wg_one_);
  cl_kernel tot = u_.kernel(prog, "pc_total");
  set_args(tot, sums, stats, inv);
  u_.enqueue(tot, 1, 1);
  cl_kernel sc = u_.kernel(prog, "pc_scale");
  set_args(sc, P, inv);
  u_.enqueue(sc, g, kCellGroup);
}

void PoseCellsDevice::enqueue_translate(double v) {
  // plan_ outlives the writes: the queue is waited on (read_centre, or the block's finish) before
  // the next translation replaces it.
  plan_ = plan_translation(p_, b_, v);
  const TranslationPlan& plan = plan_;
  if (plan.steps == 0) return;
  write_later(u_, tw_.mem(), 0, plan.weights.size() * 4, plan.weights.data());
  write_later(u_, ts_.mem(), 0, plan.shifts.size() * 4, plan.shifts.data());
  cl_kernel k = u_.kernel(pc_program(p_, wg_one_), "pc_translate");
  cl_mem P = P_.mem(), T = t1_.mem(), tw = tw_.mem(), ts = ts_.mem();
  set_args(k, P, T, tw, ts, cl_int(plan.steps));
  u_.enqueue(k, std::size_t(p_.dim_th) * wg_one_, wg_one_);
}

void PoseCellsDevice::enqueue_rotate(double omega) {
  // The same arithmetic as PoseCellNetwork::rotate.
  if (omega == 0) return;
  const int NT = p_.dim_th;
  const double n = std::fabs(omega) / (2 * kPi / NT);
  double w = n - std::floor(n);
  if (w == 0) w = 1;
  const int sg = omega > 0 ? 1 : -1;
  const cl_int s1 = sg * int(std::floor(n)), s2 = sg * int(std::ceil(n));
  cl_kernel k = u_.kernel(pc_program(p_, wg_one_), "pc_rotate");
  cl_mem P = P_.mem(), A = a_.mem();
  set_args(k, P, A, s1, s2, cl_float(float(w)), cl_float(float(1 - w)));
  u_.enqueue(k, round_up(cells_, kCellGroup), kCellGroup);
  P_.swap(a_);
}

void PoseCellsDevice::enqueue_find_centre() {
  cl_kernel k = u_.kernel(pc_program(p_, wg_one_), "pc_find_centre");
  cl_mem P = P_.mem(), stats = stats_.mem();
  set_args(k, P, stats);
  u_.enqueue(k, wg_one_, wg_one_);
}

const PoseCellCentre& PoseCellsDevice::read_centre() {
  double s[25];
  read_bytes(u_, stats_.mem(), 0, sizeof s, s);
  if (!(s[0] > 0)) throw std::runtime_error("pose cells: the activity vanished (sum 0 after global inhibition)");
  const int N = p_.dim_xy, NT = p_.dim_th;
  constexpr int R = 3;
  // The circular-mean decode of PoseCellNetwork::find_centre (three atan2s, on the host).
  auto decode = [](const double* sum, int centre, int size) {
    double ys = 0, xs = 0;
    for (int d = -R; d <= R; ++d) {
      const int idx = wrap(centre + d, size);
      const double a = 2 * kPi * (idx + 1) / size;
      ys += sum[d + R] * std::sin(a);
      xs += sum[d + R] * std::cos(a);
    }
    double c = std::atan2(ys, xs) * size / (2 * kPi) - 1;
    if (c < 0) c += size;
    return c;
  };
  centre_.x = decode(s + 1, int(s[22]), N);
  centre_.y = decode(s + 8, int(s[23]), N);
  centre_.th = decode(s + 15, int(s[24]), NT);
  return centre_;
}

const PoseCellCentre& PoseCellsDevice::step(double v, double omega) {
  enqueue_attractor();
  enqueue_translate(v);
  enqueue_rotate(omega);
  enqueue_find_centre();
  return read_centre();
}

std::vector<float> PoseCellsDevice::read_activity() {
  std::vector<float> a(cells_);
  read_bytes(u_, P_.mem(), 0, cells_ * 4, a.data());
  return a;
}
void PoseCellsDevice::write_activity(const std::vector<float>& a) {
  if (a.size() != cells_) throw std::logic_error("pose cells: activity of the wrong size");
  write_bytes(u_, P_.mem(), 0, cells_ * 4, a.data());
}

// ---------------------------------------------------------------------------------------------
// FB4

namespace {
std::string map_update_options(std::size_t wg_one) {
  return fmt::format(
      "-D ODO_V={} -D ODO_W={} -D ODO_DT={} -D ODO_VALID={} -D ST_RESET={} -D ST_RESET_TIME={} -D ST_PHI={} -D NAV_WAYPOINT={} "
      "-D NAV_DIST={} -D NAV_BEARING={} -D RADIUS={:.17g} -D WAYPOINT_RADIUS={:.17g} -D WG_ONE={} -D WG_STEP={}",
      offsetof(OdomMsg, v), offsetof(OdomMsg, omega), offsetof(OdomMsg, dt), offsetof(OdomMsg, valid), offsetof(MapStateMsg, reset),
      offsetof(MapStateMsg, reset_time), offsetof(MapStateMsg, reset_phi), offsetof(NavMsg, waypoint), offsetof(NavMsg, subgoal_distance),
      offsetof(NavMsg, subgoal_bearing), GoalPlanner::kGoalRadius, GoalPlanner::kWaypointRadius, wg_one, kCellGroup);
}
// Iterations enqueued between two reads of the change flags in the multi-launch search.
constexpr int kSsspBatch = 8;
}  // namespace

MapUpdateDevice::MapUpdateDevice(OpenClUnit& u, const ExperienceMapParams& p, Behaviour) : u_(u) {
  require_fp64(u);
  wg_one_ = group_size(u);
  single_group_limit_ = 16 * wg_one_;
  const std::string opts = map_update_options(wg_one_);
  program_ = "ratslam.map_update " + opts;
  u.program(program_, source(ocl_kernels::kWrapPi, ocl_kernels::kMapUpdate), opts);
  // The accumulator's initial state, as OdometryAccumulator's constructor: φ = θ = the initial
  // heading, the rest zero.
  const double phi = p.initial_em_deg * kPi / 180;
  const double s[8] = {0, 0, phi, 0, 0, 0, phi, 0};
  state_.reserve(u, sizeof s);
  write_bytes(u, state_.mem(), 0, sizeof s, s);
  out_.reserve(u, 16);
  info_.reserve(u, 16);
  off_.reserve(u, 65 * 4);
  to_.reserve(u, 128 * 4);
  w_.reserve(u, 128 * 8);
  d0_.reserve(u, 64 * 8);
  d1_.reserve(u, 64 * 8);
  p0_.reserve(u, 64 * 4);
  p1_.reserve(u, 64 * 4);
  flags_.reserve(u, 64 * 4);
}

void MapUpdateDevice::enqueue_integrate(cl_mem odom, cl_mem state, cl_mem acc, cl_mem pose) {
  cl_kernel k = u_.kernel(program_, "em_integrate");
  cl_mem s = state_.mem(), st = state ? state : state_.mem();  // a valid buffer even without a state
  set_args(k, odom, st, cl_int(state ? 1 : 0), s, acc, pose);
  u_.enqueue(k, 1, 1);
}

std::vector<double> MapUpdateDevice::read_accumulator() {
  std::vector<double> v(8);
  read_bytes(u_, state_.mem(), 0, 8 * sizeof(double), v.data());
  return v;
}

std::int64_t MapUpdateDevice::nearest(cl_mem nodes, std::size_t n, std::uint32_t target) {
  if (n == 0 || target >= n) return -1;
  cl_kernel k = u_.kernel(program_, "em_nearest");
  cl_mem out = out_.mem();
  set_args(k, nodes, cl_int(n), cl_int(target), out);
  u_.enqueue(k, wg_one_, wg_one_);
  cl_int id = -1;
  read_bytes(u_, out, 0, sizeof id, &id);
  return id;
}

void MapUpdateDevice::update_graph(cl_mem links, std::size_t n_links, std::size_t n_nodes) {
  if (n_links < links_.size()) {  // not an extension of the graph held: start anew
    links_.clear();
    csr_dirty_ = true;
  }
  if (n_links > links_.size()) {
    const std::size_t first = links_.size();
    links_.resize(n_links);
    read_bytes(u_, links, first * sizeof(Link), (n_links - first) * sizeof(Link), links_.data() + first);
    csr_dirty_ = true;
  }
  if (n_nodes != graph_nodes_) csr_dirty_ = true;
  graph_nodes_ = n_nodes;
  if (csr_dirty_) upload_graph();
}

void MapUpdateDevice::load_graph(std::size_t n_nodes, const std::vector<Link>& links) {
  links_ = links;
  graph_nodes_ = n_nodes;
  upload_graph();
}

void MapUpdateDevice::upload_graph() {
  // CSR over both directions of every link, arcs per node in link order (the kernels' tie rule
  // makes the order irrelevant to the result). As GoalPlanner::shortest_paths: links naming a
  // node outside the snapshot are left out and a negative time costs 0; self-loops never
  // shorten a path and are left out too.
  const std::size_t n = graph_nodes_;
  std::vector<int> off(n + 1, 0);
  for (const Link& l : links_)
    if (l.from < n && l.to < n && l.from != l.to) ++off[l.from + 1], ++off[l.to + 1];
  for (std::size_t i = 0; i < n; ++i) off[i + 1] += off[i];
  std::vector<int> to(std::size_t(off[n]) + 1, 0), fill(off.begin(), off.end() - 1);
  std::vector<double> w(to.size(), 0.0);
  for (const Link& l : links_) {
    if (!(l.from < n && l.to < n && l.from != l.to)) continue;
    const double c = std::max(0.0, l.t);
    to[std::size_t(fill[l.from])] = int(l.to), w[std::size_t(fill[l.from]++)] = c;
    to[std::size_t(fill[l.to])] = int(l.from), w[std::size_t(fill[l.to]++)] = c;
  }
  off_.reserve(u_, off.size() * 4);
  to_.reserve(u_, to.size() * 4);
  w_.reserve(u_, w.size() * 8);
  write_later(u_, off_.mem(), 0, off.size() * 4, off.data());
  write_later(u_, to_.mem(), 0, to.size() * 4, to.data());
  write_later(u_, w_.mem(), 0, w.size() * 8, w.data());
  d0_.reserve(u_, std::max<std::size_t>(n, 1) * 8);
  d1_.reserve(u_, std::max<std::size_t>(n, 1) * 8);
  p0_.reserve(u_, std::max<std::size_t>(n, 1) * 4);
  p1_.reserve(u_, std::max<std::size_t>(n, 1) * 4);
  check(clFinish(u_.queue()), "clFinish");  // the host vectors go out of scope
  csr_nodes_ = n;
  csr_dirty_ = false;
}

int MapUpdateDevice::shortest_paths(std::uint32_t source) {
  const std::size_t n = csr_nodes_;
  if (source >= n) throw std::logic_error("map update: shortest paths from a node outside the graph");
  // Bellman–Ford needs at most n − 1 iterations that change something (a shortest path has at
  // most n − 1 arcs); the tie rule only lowers predecessor ids at equal distance, which may add
  // as many again. One more detects the fixed point.
  const int max_iter = int(2 * n + 2);
  cl_mem off = off_.mem(), to = to_.mem(), w = w_.mem(), d0 = d0_.mem(), p0 = p0_.mem(), d1 = d1_.mem(), p1 = p1_.mem();
  std::size_t arcs = 0;
  for (const Link& l : links_) arcs += (l.from < n && l.to < n && l.from != l.to) ? 2 : 0;
  if (n + arcs <= single_group_limit_) {
    cl_kernel k = u_.kernel(program_, "em_sssp_group");
    cl_mem info = info_.mem();
    set_args(k, off, to, w, cl_int(n), cl_int(source), d0, p0, d1, p1, cl_int(max_iter), info);
    u_.enqueue(k, wg_one_, wg_one_);
    cl_int r[2] = {0, 0};
    read_bytes(u_, info, 0, sizeof r, r);
    if (!r[1]) throw std::logic_error("map update: shortest paths did not converge");
    return r[0];
  }
  cl_kernel ki = u_.kernel(program_, "em_sssp_init");
  set_args(ki, d0, p0, cl_int(n), cl_int(source));
  u_.enqueue(ki, round_up(n, kCellGroup), kCellGroup);
  cl_kernel ks = u_.kernel(program_, "em_sssp_step");
  const std::size_t groups = round_up(n, kCellGroup) / kCellGroup;
  flags_.reserve(u_, std::size_t(kSsspBatch) * groups * 4);
  std::vector<cl_int> flags(std::size_t(kSsspBatch) * groups);
  int it = 0;
  while (it < max_iter) {
    // A batch of iterations, each writing its own row of change flags; iterations after the
    // fixed point change nothing, so running a few too many is harmless.
    for (int b = 0; b < kSsspBatch; ++b, ++it) {
      const bool odd = it & 1;
      cl_mem dc = odd ? d1 : d0, pc = odd ? p1 : p0, dn = odd ? d0 : d1, pn = odd ? p0 : p1;
      cl_mem fl = flags_.mem();
      set_args(ks, off, to, w, cl_int(n), dc, pc, dn, pn, fl, cl_int(std::size_t(b) * groups));
      u_.enqueue(ks, groups * kCellGroup, kCellGroup);
    }
    read_bytes(u_, flags_.mem(), 0, flags.size() * 4, flags.data());
    for (int b = 0; b < kSsspBatch; ++b) {
      bool any = false;
      for (std::size_t g = 0; g < groups; ++g) any |= flags[std::size_t(b) * groups + g] != 0;
      if (!any) return it - kSsspBatch + b + 1;  // both buffers hold the fixed point
    }
  }
  throw std::logic_error("map update: shortest paths did not converge");
}

double MapUpdateDevice::read_distance(std::uint32_t node) {
  if (node >= csr_nodes_) throw std::logic_error("map update: distance of a node outside the graph");
  double d = 0;
  read_bytes(u_, d0_.mem(), std::size_t(node) * 8, 8, &d);
  return d;
}

void MapUpdateDevice::read_paths(std::vector<double>& dist, std::vector<std::int64_t>& pred) {
  const std::size_t n = csr_nodes_;
  dist.assign(n, 0.0);
  std::vector<cl_int> p(n, -1);
  if (n) {
    read_later(u_, d0_.mem(), 0, n * 8, dist.data());
    read_later(u_, p0_.mem(), 0, n * 4, p.data());
    check(clFinish(u_.queue()), "clFinish");
  }
  pred.assign(p.begin(), p.end());
}

void MapUpdateDevice::enqueue_waypoint(cl_mem nodes, std::size_t n, std::size_t pred_n, std::uint32_t goal, std::uint32_t current,
                                       cl_mem nav) {
  if (goal >= n || current >= n) throw std::logic_error("map update: waypoint of a node outside the map");
  cl_kernel k = u_.kernel(program_, "em_waypoint");
  cl_mem pred = p0_.mem();
  set_args(k, nodes, cl_int(n), pred, cl_int(std::min(pred_n, csr_nodes_)), cl_int(goal), cl_int(current), nav);
  u_.enqueue(k, 1, 1);
}

// ---------------------------------------------------------------------------------------------
// FB5

void relax_jacobi(std::vector<Experience>& nodes, const std::vector<Link>& links, double c, int loops) {
  const double two_pi = 2 * kPi;
  auto wrap_pi = [&](double a) {
    if (a > 3 * kPi || a < -3 * kPi) a = std::fmod(a, two_pi);
    if (a > kPi) a -= two_pi;
    else if (a <= -kPi) a += two_pi;
    if (a > kPi) a -= two_pi;
    else if (a <= -kPi) a += two_pi;
    return a;
  };
  std::vector<std::vector<int>> adj(nodes.size());
  for (std::size_t l = 0; l < links.size(); ++l) {
    adj[links[l].from].push_back(int(2 * l));
    adj[links[l].to].push_back(int(2 * l + 1));
  }
  std::vector<double> res(links.size() * 3);
  for (int it = 0; it < loops; ++it) {
    for (std::size_t l = 0; l < links.size(); ++l) {
      const Link& k = links[l];
      const Experience& a = nodes[k.from];
      const Experience& b = nodes[k.to];
      const double px = a.x + k.d * std::cos(a.th + k.h), py = a.y + k.d * std::sin(a.th + k.h);
      res[3 * l] = b.x - px;
      res[3 * l + 1] = b.y - py;
      res[3 * l + 2] = wrap_pi(b.th - (a.th + k.f));
    }
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      if (adj[i].empty()) continue;
      double sx = 0, sy = 0, sth = 0;
      for (int e : adj[i]) {
        const std::size_t l = std::size_t(e >> 1);
        const double sign = (e & 1) ? -1.0 : 1.0;
        sx += sign * res[3 * l];
        sy += sign * res[3 * l + 1];
        sth += sign * res[3 * l + 2];
      }
      const double k = c / double(adj[i].size());
      nodes[i].x += k * sx;
      nodes[i].y += k * sy;
      nodes[i].th = wrap_pi(nodes[i].th + k * sth);
    }
  }
}

MapDevice::MapDevice(OpenClUnit& u, const ExperienceMapParams& p, Behaviour b) : u_(u), p_(p), b_(b), map_(p, b) {
  require_fp64(u);
  u.program("ratslam.relax", source(ocl_kernels::kWrapPi, ocl_kernels::kRelax));
  wg_one_ = group_size(u);
  single_group_limit_ = 16 * wg_one_;
  nodes_.reserve(u, 64 * sizeof(Experience));
  links_.reserve(u, 64 * sizeof(Link));
  adj_off_.reserve(u, 65 * 4);
  adj_.reserve(u, 128 * 4);
  res_.reserve(u, 64 * 24);
}

void MapDevice::fetch_poses(std::initializer_list<std::uint32_t> ids) {
  // The host map keeps the structure; the relaxed poses live on the device and are read back
  // into the host map's elements.
  bool any = false;
  for (std::uint32_t id : ids) {
    if (id >= map_.experiences().size()) continue;
    Experience& e = map_.experience_pose_slot(id);
    read_later(u_, nodes_.mem(), std::size_t(id) * sizeof(Experience), sizeof(Experience), &e);
    any = true;
  }
  if (any) check(clFinish(u_.queue()), "clFinish");
}

void MapDevice::upload_structure(std::size_t first_node, std::size_t first_link) {
  const auto& ex = map_.experiences();
  const auto& ln = map_.links();
  nodes_.reserve(u_, ex.size() * sizeof(Experience));
  links_.reserve(u_, ln.size() * sizeof(Link));
  if (ex.size() > first_node)
    write_bytes(u_, nodes_.mem(), first_node * sizeof(Experience), (ex.size() - first_node) * sizeof(Experience), ex.data() + first_node);
  if (ln.size() > first_link) {
    write_bytes(u_, links_.mem(), first_link * sizeof(Link), (ln.size() - first_link) * sizeof(Link), ln.data() + first_link);
    // Adjacency in link order per node (the order of relax_jacobi's sums).
    std::vector<std::vector<int>> adj(ex.size());
    for (std::size_t l = 0; l < ln.size(); ++l) {
      adj[ln[l].from].push_back(int(2 * l));
      adj[ln[l].to].push_back(int(2 * l + 1));
    }
    std::vector<int> off(ex.size() + 1, 0), flat;
    flat.reserve(2 * ln.size());
    for (std::size_t i = 0; i < ex.size(); ++i) {
      flat.insert(flat.end(), adj[i].begin(), adj[i].end());
      off[i + 1] = int(flat.size());
    }
    adj_off_.reserve(u_, off.size() * 4);
    adj_.reserve(u_, flat.size() * 4);
    res_.reserve(u_, ln.size() * 24);
    write_bytes(u_, adj_off_.mem(), 0, off.size() * 4, off.data());
    write_bytes(u_, adj_.mem(), 0, flat.size() * 4, flat.data());
  } else if (ex.size() > first_node) {
    // New nodes without links: extend the offsets (their lists are empty).
    std::vector<int> off(ex.size() + 1);
    adj_off_.reserve(u_, off.size() * 4);
    read_bytes(u_, adj_off_.mem(), 0, (first_node + 1) * 4, off.data());
    for (std::size_t i = first_node + 1; i <= ex.size(); ++i) off[i] = off[first_node];
    write_bytes(u_, adj_off_.mem(), 0, off.size() * 4, off.data());
  }
}

void MapDevice::enqueue_relax() {
  const auto nn = map_.experiences().size(), nl = map_.links().size();
  if (nl == 0 || p_.loops <= 0) return;
  if (nn + nl <= single_group_limit_) {
    cl_kernel k = u_.kernel("ratslam.relax", "em_relax_group");
    cl_mem nodes = nodes_.mem(), links = links_.mem(), off = adj_off_.mem(), adj = adj_.mem(), res = res_.mem();
    set_args(k, nodes, cl_int(nn), links, cl_int(nl), off, adj, res, cl_double(p_.correction), cl_int(p_.loops));
    u_.enqueue(k, wg_one_, wg_one_);
    return;
  }
  cl_kernel kr = u_.kernel("ratslam.relax", "em_link_residuals");
  cl_kernel kn = u_.kernel("ratslam.relax", "em_node_update");
  cl_mem nodes = nodes_.mem(), links = links_.mem(), off = adj_off_.mem(), adj = adj_.mem(), res = res_.mem();
  set_args(kr, nodes, links, cl_int(nl), res);
  set_args(kn, nodes, cl_int(nn), off, adj, res, cl_double(p_.correction));
  for (int it = 0; it < p_.loops; ++it) {
    u_.enqueue(kr, round_up(nl, kCellGroup), kCellGroup);
    u_.enqueue(kn, round_up(nn, kCellGroup), kCellGroup);
  }
}

AccumulatorReset MapDevice::process(const ActionResult& a, const Accumulated& acc, std::int64_t frame) {
  const std::size_t n0 = map_.experiences().size(), l0 = map_.links().size();
  if (a.action != Action::None) {
    // The poses apply() reads: the current node (a new node's origin and link), src and dst.
    fetch_poses({map_.current(), a.src, a.dst});
  }
  AccumulatorReset r = map_.apply(a, acc, frame);
  upload_structure(n0, l0);
  if (a.action != Action::None || !b_.relax_on_action_only()) enqueue_relax();
  return r;
}

std::vector<Experience> MapDevice::read_nodes() {
  std::vector<Experience> v(map_.experiences().size());
  if (!v.empty()) read_bytes(u_, nodes_.mem(), 0, v.size() * sizeof(Experience), v.data());
  return v;
}

void MapDevice::load(const std::vector<Experience>& nodes, const std::vector<Link>& links) {
  map_ = ExperienceMap(p_, b_);
  for (const Experience& e : nodes) map_.add_experience(e);
  for (const Link& l : links) map_.add_link(l);
  std::vector<int> off(nodes.size() + 1, 0);
  adj_off_.reserve(u_, off.size() * 4);
  write_bytes(u_, adj_off_.mem(), 0, off.size() * 4, off.data());
  upload_structure(0, 0);
}

}  // namespace adequa::ratslam::opencl
#endif
