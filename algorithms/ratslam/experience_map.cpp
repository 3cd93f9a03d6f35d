#include "algorithms/ratslam/experience_map.hpp"

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/dijkstra_shortest_paths.hpp>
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

int ExperienceMap::relax_while_moving(double tolerance) {
  const double c = p_.correction, tol = tolerance;
  if (settled_) {
    // Settled before: only the links added since can move anything. If each of them is already
    // satisfied within the tolerance (a new node placed by the odometry it is linked with), a
    // pass would move nothing beyond it either.
    bool quiet = true;
    for (std::size_t li = settled_links_; li < links_.size() && quiet; ++li) {
      const Link& l = links_[li];
      const Experience& from = ex_[l.from];
      const Experience& to = ex_[l.to];
      const double ex = to.x - (from.x + l.d * std::cos(from.th + l.h));
      const double ey = to.y - (from.y + l.d * std::sin(from.th + l.h));
      const double dth = wrap_pi(to.th - (from.th + l.f));
      quiet = std::max({std::fabs(c * ex), std::fabs(c * ey), std::fabs(c * dth)}) <= tol;
    }
    settled_links_ = links_.size();
    if (quiet) return 0;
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

AccumulatorReset ExperienceMap::process(const ActionResult& a, const Accumulated& acc, std::int64_t frame) {
  AccumulatorReset r = apply(a, acc, frame);
  if (b_.relax_on_action_only()) {
    if (a.action != Action::None) relax();  // the reference: exp_loops passes on action frames
  } else {
    relax_while_moving();
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// GoalPlanner (FB4, §4.5)

bool GoalPlanner::add_goal(const MapView& map, double x, double y) {
  if (goals_.size() >= kMaxGoals) {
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
  goals_.push_back(std::uint32_t(best));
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
  if (goals_.empty() || map.nodes.empty() || map.current >= map.nodes.size()) return;
  const Experience& cur = map.nodes[map.current];
  const Experience& goal = map.nodes[goals_.front()];
  if (std::hypot(goal.x - cur.x, goal.y - cur.y) < kGoalRadius) {
    goals_.erase(goals_.begin());
    ++nav_.reached;
    timeout_.reset();
  } else if (timeout_ && now > *timeout_) {
    goals_.erase(goals_.begin());
    ++nav_.timed_out;
    timeout_.reset();
  }
  if (goals_.empty()) return;
  if (!timeout_) {
    std::vector<double> dist;
    shortest_paths(map, map.current, dist, next_);
    const double dg = dist[goals_.front()];
    if (!std::isfinite(dg) || dg == std::numeric_limits<double>::max()) {
      goals_.erase(goals_.begin());
      ++nav_.unreachable;
      return;
    }
    timeout_ = now + dg;
  }
  // Waypoint: walk from the goal towards the current node (excluded); stop at the first node
  // within 0.2 m of the robot, else take the node next to the current one on the path.
  std::int64_t node = goals_.front(), before_current = -1;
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
  if (waypoint < 0) waypoint = before_current >= 0 ? before_current : std::int64_t(goals_.front());
  nav_.goal = goals_.front();
  nav_.waypoint = waypoint;
  const Experience& w = map.nodes[std::size_t(waypoint)];
  nav_.subgoal_distance = std::hypot(w.x - cur.x, w.y - cur.y);
  nav_.subgoal_bearing = wrap_pi(std::atan2(w.y - cur.y, w.x - cur.x) - cur.th);
}

}  // namespace adequa::ratslam
