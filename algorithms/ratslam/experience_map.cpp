#include "algorithms/ratslam/experience_map.hpp"

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/dijkstra_shortest_paths.hpp>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace adequa::ratslam {

namespace {
constexpr double kPi = std::numbers::pi;
// wrap_π: into (−π, π].
double wrap_pi(double a) {
  // Angles here are sums of a few wrapped angles: a conditional step is exact and much cheaper
  // than fmod in the relaxation loop; fmod only for far-out values.
  if (a > 3 * kPi || a < -3 * kPi) a = std::fmod(a, 2 * kPi);
  if (a > kPi) a -= 2 * kPi;
  else if (a <= -kPi) a += 2 * kPi;
  if (a > kPi) a -= 2 * kPi;
  else if (a <= -kPi) a += 2 * kPi;
  return a;
}
// The smallest signed angle from a to b.
double signed_delta(double a, double b) { return wrap_pi(b - a); }
}  // namespace

// ---------------------------------------------------------------------------------------------
// OdometryAccumulator (FB4, §4.1)

OdometryAccumulator::OdometryAccumulator(const ExperienceMapParams& p, Behaviour) {
  acc_.phi = p.initial_em_deg * kPi / 180;
  th_ = acc_.phi;
}

void OdometryAccumulator::apply(const AccumulatorReset& r) {
  if (!r.reset) return;
  acc_.dx = acc_.dy = 0;
  acc_.phi = r.phi;
  if (r.reset_time) acc_.tau = 0;
}

void OdometryAccumulator::integrate(double v, double omega, double dt) {
  // The heading is updated before the translation (§4.1).
  acc_.phi = wrap_pi(acc_.phi + omega * dt);
  acc_.dx += v * dt * std::cos(acc_.phi);
  acc_.dy += v * dt * std::sin(acc_.phi);
  acc_.tau += dt;
  th_ = wrap_pi(th_ + omega * dt);
  x_ += v * dt * std::cos(th_);
  y_ += v * dt * std::sin(th_);
  time_ += dt;
}

// ---------------------------------------------------------------------------------------------
// ExperienceMap (FB5, §4.2–4.3)

ExperienceMap::ExperienceMap(const ExperienceMapParams& p, Behaviour b) : p_(p), b_(b) {}

std::uint32_t ExperienceMap::add_experience(const Experience& e) {
  ex_.push_back(e);
  out_.emplace_back();
  in_.emplace_back();
  return std::uint32_t(ex_.size() - 1);
}

void ExperienceMap::add_link(const Link& l) {
  out_[l.from].push_back(std::uint32_t(links_.size()));
  in_[l.to].push_back(std::uint32_t(links_.size()));
  links_.push_back(l);
}

Link ExperienceMap::make_link(std::uint32_t from, std::uint32_t to, const Accumulated& acc, double rel) const {
  Link l;
  l.from = from;
  l.to = to;
  l.d = std::hypot(acc.dx, acc.dy);
  l.h = signed_delta(ex_[from].th, std::atan2(acc.dy, acc.dx));
  l.f = signed_delta(ex_[from].th, wrap_pi(acc.phi + rel));
  l.t = acc.tau;
  return l;
}

AccumulatorReset ExperienceMap::set_current(std::uint32_t id, double rel) {
  AccumulatorReset r;
  // The reference's SET ignores a SET to the current node, which only happens for the very first
  // experience: the motion before it is then counted twice (§8.10).
  if (id == current_ && b_.first_set_returns()) return r;
  current_ = id;
  r.reset = true;
  r.phi = wrap_pi(ex_[id].th + rel);
  r.reset_time = !b_.cumulative_link_time();  // §8.9: fixed, a link's t is its traversal time
  return r;
}

AccumulatorReset ExperienceMap::apply(const ActionResult& a, const Accumulated& acc, std::int64_t frame) {
  switch (a.action) {
    case Action::None: return {};
    case Action::CreateNode: {
      Experience e;
      const double x0 = ex_.empty() ? 0.0 : ex_[current_].x, y0 = ex_.empty() ? 0.0 : ex_[current_].y;
      e.x = x0 + acc.dx;
      e.y = y0 + acc.dy;
      e.th = wrap_pi(acc.phi);
      e.vt = a.vt;
      e.frame = frame;
      const bool first = ex_.empty();
      const std::uint32_t id = add_experience(e);
      if (!first) add_link(make_link(current_, id, acc, 0));
      return set_current(id, 0);
    }
    case Action::CreateEdge: {
      if (a.src >= ex_.size() || a.dst >= ex_.size())
        throw std::logic_error("experience map: CREATE_EDGE between unknown experiences");
      bool linked = false;
      for (std::uint32_t li : out_[a.src]) linked |= links_[li].to == a.dst;
      for (std::uint32_t li : out_[a.dst]) linked |= links_[li].to == a.src;
      if (!linked) {
        add_link(make_link(a.src, a.dst, acc, a.rel_rad));
        ++loop_closures_;
      }
      return set_current(a.dst, a.rel_rad);
    }
    case Action::SetNode:
      if (a.dst >= ex_.size()) throw std::logic_error("experience map: SET_NODE of an unknown experience");
      return set_current(a.dst, a.rel_rad);
  }
  return {};
}

// One Gauss–Seidel pass over every link, in creation order (§4.3); relax() and
// relax_while_moving() run the same passes, so the same number of passes gives the same bits.
void ExperienceMap::relax_pass() {
  const double c = p_.correction;
  for (std::size_t i = 0; i < ex_.size(); ++i)
    for (std::uint32_t li : out_[i]) {
      const Link& l = links_[li];
      Experience& from = ex_[l.from];
      Experience& to = ex_[l.to];
      const double px = from.x + l.d * std::cos(from.th + l.h);
      const double py = from.y + l.d * std::sin(from.th + l.h);
      const double ex = to.x - px, ey = to.y - py;
      from.x += c * ex;
      from.y += c * ey;
      to.x -= c * ex;
      to.y -= c * ey;
      const double dth = wrap_pi(to.th - (from.th + l.f));
      from.th = wrap_pi(from.th + c * dth);
      to.th = wrap_pi(to.th - c * dth);
    }
}

void ExperienceMap::relax() {
  for (int loop = 0; loop < p_.loops; ++loop) relax_pass();
}

bool ExperienceMap::new_links_fit(double tolerance) {
  // Settled before: only the links added since can move anything. If each of them is already
  // satisfied within the tolerance (a new node placed by the odometry it is linked with), a
  // pass would move nothing beyond it either.
  const double c = p_.correction;
  bool quiet = true;
  for (std::size_t li = settled_links_; li < links_.size() && quiet; ++li) {
    const Link& l = links_[li];
    const Experience& from = ex_[l.from];
    const Experience& to = ex_[l.to];
    const double ex = to.x - (from.x + l.d * std::cos(from.th + l.h));
    const double ey = to.y - (from.y + l.d * std::sin(from.th + l.h));
    const double dth = wrap_pi(to.th - (from.th + l.f));
    quiet = std::max({std::fabs(c * ex), std::fabs(c * ey), std::fabs(c * dth)}) <= tolerance;
  }
  settled_links_ = links_.size();
  return quiet;
}

int ExperienceMap::relax_while_moving(double tolerance) {
  const double tol = tolerance;
  if (settled_) {
    if (new_links_fit(tol)) return 0;
    settled_ = false;
  }
  int passes = 0;
  while (passes < p_.loops) {
    ++passes;
    // Where the nodes were before this pass: the pass's net movement decides. (Single link
    // corrections never vanish on a loop whose odometry disagrees — Gauss–Seidel then settles
    // into a pass that ends where it started — so they cannot be the test.)
    before_.resize(ex_.size() * 3);
    for (std::size_t i = 0; i < ex_.size(); ++i) {
      before_[3 * i] = ex_[i].x;
      before_[3 * i + 1] = ex_[i].y;
      before_[3 * i + 2] = ex_[i].th;
    }
    relax_pass();
    double moved = 0;
    for (std::size_t i = 0; i < ex_.size(); ++i)
      moved = std::max({moved, std::fabs(ex_[i].x - before_[3 * i]), std::fabs(ex_[i].y - before_[3 * i + 1]),
                        std::fabs(wrap_pi(ex_[i].th - before_[3 * i + 2]))});
    if (moved <= tol) {
      settled_ = true;
      settled_links_ = links_.size();
      break;
    }
  }
  return passes;
}

// The fixed point of relax_pass() (see the header for the equations; ratslam.md §4.3).
//
// Derivation. Per coordinate, link l's update is p ← p − c·a_l·(a_lᵀp − b_l), with a_l the
// incidence row (−1 at from, +1 at to; |a_l|² = 2, so c = 0.5 is the orthogonal projection onto
// a_lᵀp = b_l: cyclic Kaczmarz, i.e. SOR with ω = 2c on A·Aᵀ·y = b − A·p₀ for p = p₀ + Aᵀy).
// Writing one pass in y and asking that it change p by nothing (it may change y by z with
// Aᵀz = 0) gives (I/c + L)·z + A·p = b with L_qr = a_qᵀa_r for pass positions r < q. The
// symmetric part of I/c + L on {Aᵀz = 0} is (1/c − 1)·I, so the system is regular for c < 1
// once one node per component is held (p is defined up to a shift per component; the passes
// keep each component's sum, so that shift is the starting centroid).
// Headings follow the same passes with b_l = f_l lifted by the residual's current branch of
// wrap_π; the positions' b_l use the heading of 'from' at the moment the pass reaches link l
// (before that link's own heading update), which one heading pass from the fixed point gives.
bool ExperienceMap::relax_to_fixed_point(double tolerance) {
  const std::size_t n = ex_.size();
  const double c = p_.correction;
  if (n == 0 || links_.empty()) return true;
  if (!(c > 0 && c < 1)) return false;

  // Pass order: experiences in id order, each one's outgoing links in creation order. A link
  // from a node to itself moves nothing in a pass (both corrections land on one node) and is left
  // out.
  std::vector<std::uint32_t> order;
  order.reserve(links_.size());
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t li : out_[i])
      if (links_[li].from != links_[li].to) order.push_back(li);
  const std::size_t m = order.size();
  if (m == 0) return true;

  // Components (union–find); the smallest id of each is held at 0 in the solve.
  std::vector<std::uint32_t> root(n);
  for (std::size_t i = 0; i < n; ++i) root[i] = std::uint32_t(i);
  auto find = [&](std::uint32_t v) {
    while (root[v] != v) v = root[v] = root[root[v]];
    return v;
  };
  for (std::uint32_t li : order) {
    std::uint32_t a = find(links_[li].from), b = find(links_[li].to);
    if (a != b) root[std::max(a, b)] = std::min(a, b);
  }
  std::vector<std::int64_t> col(n, -1);  // unknown index of a node's coordinate, −1 when held
  std::int64_t nx = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (find(std::uint32_t(i)) != i) col[i] = std::int64_t(m) + nx++;
  const Eigen::Index size = Eigen::Index(m) + Eigen::Index(nx);

  // The system [I/c + L, A; Aᵀ, 0] over (z, p) without the held nodes' columns and rows.
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(7 * m);
  std::vector<std::vector<std::pair<std::uint32_t, int>>> inc(n);  // node → (pass position, sign)
  for (std::size_t q = 0; q < m; ++q) {
    const Link& l = links_[order[q]];
    t.emplace_back(Eigen::Index(q), Eigen::Index(q), 1.0 / c);
    for (auto [v, s] : {std::pair{l.from, -1}, std::pair{l.to, +1}}) {
      for (auto [r, sr] : inc[v]) t.emplace_back(Eigen::Index(q), Eigen::Index(r), double(s * sr));
      inc[v].emplace_back(std::uint32_t(q), s);
      if (col[v] >= 0) {
        t.emplace_back(Eigen::Index(q), Eigen::Index(col[v]), double(s));
        t.emplace_back(Eigen::Index(col[v]), Eigen::Index(q), double(s));
      }
    }
  }
  Eigen::SparseMatrix<double> K(size, size);
  K.setFromTriplets(t.begin(), t.end());  // sums duplicates: two links between the same nodes
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu;
  lu.analyzePattern(K);
  lu.factorize(K);
  if (lu.info() != Eigen::Success) return false;

  // Solves for one coordinate: b per pass position in, node values out (held nodes 0, then each
  // component shifted back to the centroid of `start`).
  std::vector<double> sum0(n), sum1(n), count(n);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(size), sol;
  auto solve = [&](const std::vector<double>& b, const std::vector<double>& start, std::vector<double>& out) {
    for (std::size_t q = 0; q < m; ++q) rhs[Eigen::Index(q)] = b[q];
    sol = lu.solve(rhs);
    out.assign(n, 0.0);
    std::fill(sum0.begin(), sum0.end(), 0.0);
    std::fill(sum1.begin(), sum1.end(), 0.0);
    std::fill(count.begin(), count.end(), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      if (col[i] >= 0) out[i] = sol[Eigen::Index(col[i])];
      const std::uint32_t r = find(std::uint32_t(i));
      sum0[r] += start[i];
      sum1[r] += out[i];
      count[r] += 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t r = find(std::uint32_t(i));
      out[i] += (sum0[r] - sum1[r]) / count[r];
    }
    return lu.info() == Eigen::Success && sol.allFinite();
  };

  // Headings, lifted: each node's current value, each link's target on the branch of its
  // current residual (wrap_π(θ_to − θ_from − f) = θ_to − θ_from − b).
  std::vector<double> th0(n), th, bth(m), thfrom(m), b(m), x0(n), y0(n), x, y;
  for (std::size_t i = 0; i < n; ++i) {
    th0[i] = ex_[i].th;
    x0[i] = ex_[i].x;
    y0[i] = ex_[i].y;
  }
  for (std::size_t q = 0; q < m; ++q) {
    const Link& l = links_[order[q]];
    const double raw = th0[l.to] - th0[l.from];
    bth[q] = raw - wrap_pi(raw - l.f);
  }
  constexpr int kBranchRounds = 4;
  bool consistent = false;
  for (int round = 0; round < kBranchRounds && !consistent; ++round) {
    if (round > 0) ++stats_.branch_rounds;
    if (!solve(bth, th0, th)) return false;
    // One heading pass from the fixed point, as relax_pass() runs it but unwrapped: the heading
    // each link's position update sees, and whether every residual stayed on its branch.
    std::vector<double> cyc = th;
    consistent = true;
    for (std::size_t q = 0; q < m; ++q) {
      const Link& l = links_[order[q]];
      const double raw = cyc[l.to] - cyc[l.from];
      const double lifted = raw - bth[q], wrapped = wrap_pi(raw - l.f);
      if (std::fabs(lifted - wrapped) > 1e-9) {
        bth[q] = raw - wrapped;  // the branch the passes would use here
        consistent = false;
      }
      thfrom[q] = cyc[l.from];
      cyc[l.from] += c * lifted;
      cyc[l.to] -= c * lifted;
    }
  }
  if (!consistent) return false;

  // Positions given the headings of the cycle.
  for (std::size_t q = 0; q < m; ++q) {
    const Link& l = links_[order[q]];
    b[q] = l.d * std::cos(thfrom[q] + l.h);
  }
  if (!solve(b, x0, x)) return false;
  for (std::size_t q = 0; q < m; ++q) {
    const Link& l = links_[order[q]];
    b[q] = l.d * std::sin(thfrom[q] + l.h);
  }
  if (!solve(b, y0, y)) return false;

  // Check with one real pass that it is the fixed point (restoring the solution), else give the
  // old poses back.
  for (std::size_t i = 0; i < n; ++i) {
    ex_[i].x = x[i];
    ex_[i].y = y[i];
    ex_[i].th = wrap_pi(th[i]);
  }
  before_.resize(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    before_[3 * i] = ex_[i].x;
    before_[3 * i + 1] = ex_[i].y;
    before_[3 * i + 2] = ex_[i].th;
  }
  relax_pass();
  double moved = 0;
  for (std::size_t i = 0; i < n; ++i) {
    moved = std::max({moved, std::fabs(ex_[i].x - before_[3 * i]), std::fabs(ex_[i].y - before_[3 * i + 1]),
                      std::fabs(wrap_pi(ex_[i].th - before_[3 * i + 2]))});
    ex_[i].x = before_[3 * i];
    ex_[i].y = before_[3 * i + 1];
    ex_[i].th = before_[3 * i + 2];
  }
  if (!(moved <= tolerance)) {
    for (std::size_t i = 0; i < n; ++i) {
      ex_[i].x = x0[i];
      ex_[i].y = y0[i];
      ex_[i].th = th0[i];
    }
    return false;
  }
  return true;
}

int ExperienceMap::settle(double tolerance) {
  if (p_.loops <= 0) return 0;  // exp_loops = 0: no relaxation, as in relax()
  if (settled_) {
    if (new_links_fit(tolerance)) return 0;
    settled_ = false;
  }
  if (relax_to_fixed_point(tolerance)) {
    ++stats_.solves;
    settled_ = true;
    settled_links_ = links_.size();
    return 1;
  }
  ++stats_.fallbacks;
  stats_.fallback_passes += std::uint64_t(relax_while_moving(tolerance));
  return 0;
}

AccumulatorReset ExperienceMap::process(const ActionResult& a, const Accumulated& acc, std::int64_t frame) {
  AccumulatorReset r = apply(a, acc, frame);
  if (b_.relax_on_action_only()) {
    if (a.action != Action::None) relax();  // the reference: exp_loops passes on action frames
  } else {
    settle();
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// GoalPlanner (FB4, §4.5)

bool GoalPlanner::add_goal(const MapView& map, double x, double y) {
  if (queue_.goals.size() >= kMaxGoals) {
    ++nav_.rejected;
    return false;
  }
  std::int64_t best = -1;
  double bd = kGoalRadius;
  for (std::size_t i = 0; i < map.nodes.size(); ++i) {
    const double d = std::hypot(map.nodes[i].x - x, map.nodes[i].y - y);
    if (d < bd) {
      bd = d;
      best = std::int64_t(i);
    }
  }
  if (best < 0) {
    ++nav_.rejected;
    return false;
  }
  queue_.goals.push_back(std::uint32_t(best));
  ++nav_.goals_set;
  return true;
}

void GoalPlanner::shortest_paths(const MapView& map, std::uint32_t source, std::vector<double>& dist, std::vector<std::int64_t>& pred) {
  using G = boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS, boost::no_property,
                                  boost::property<boost::edge_weight_t, double>>;
  const std::size_t n = map.nodes.size();
  G g(n);
  for (const Link& l : map.links)
    if (l.from < n && l.to < n) boost::add_edge(l.from, l.to, std::max(0.0, l.t), g);
  std::vector<std::size_t> p(n);
  dist.assign(n, 0.0);
  boost::dijkstra_shortest_paths(g, source, boost::predecessor_map(p.data()).distance_map(dist.data()));
  pred.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i)
    if (p[i] != i) pred[i] = std::int64_t(p[i]);
}

void GoalPlanner::update(const MapView& map, double now) {
  nav_.goal = nav_.waypoint = -1;
  nav_.subgoal_distance = nav_.subgoal_bearing = 0;
  if (queue_.goals.empty() || map.nodes.empty() || map.current >= map.nodes.size()) return;
  const Experience& cur = map.nodes[map.current];
  const Experience& first = map.nodes[queue_.goals.front()];
  const std::int64_t active = queue_.advance(std::hypot(first.x - cur.x, first.y - cur.y) < kGoalRadius, now, nav_, [&](std::uint32_t goal) {
    std::vector<double> dist;
    shortest_paths(map, map.current, dist, next_);
    return dist[goal];
  });
  if (active < 0) return;
  // Waypoint: walk from the goal towards the current node (excluded); stop at the first node
  // within 0.2 m of the robot, else take the node next to the current one on the path.
  std::int64_t node = active, before_current = -1;
  std::int64_t waypoint = -1;
  for (std::size_t guard = 0; node >= 0 && guard <= map.nodes.size(); ++guard) {
    if (node == std::int64_t(map.current)) break;  // the robot's own node is no waypoint
    const Experience& e = map.nodes[std::size_t(node)];
    if (std::hypot(e.x - cur.x, e.y - cur.y) < kWaypointRadius) {
      waypoint = node;
      break;
    }
    const std::int64_t p = std::size_t(node) < next_.size() ? next_[std::size_t(node)] : -1;
    if (p == std::int64_t(map.current)) before_current = node;
    node = p;
  }
  if (waypoint < 0) waypoint = before_current >= 0 ? before_current : active;
  nav_.goal = active;
  nav_.waypoint = waypoint;
  const Experience& w = map.nodes[std::size_t(waypoint)];
  nav_.subgoal_distance = std::hypot(w.x - cur.x, w.y - cur.y);
  nav_.subgoal_bearing = wrap_pi(std::atan2(w.y - cur.y, w.x - cur.x) - cur.th);
}

}  // namespace adequa::ratslam
