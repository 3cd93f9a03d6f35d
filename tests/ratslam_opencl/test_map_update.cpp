// FB4's device parts (MapUpdateDevice) against the cpu code they replace (ratslam.md §4.1, §4.5):
// the shortest paths against GoalPlanner::shortest_paths (Boost.Graph's Dijkstra) on random
// graphs, the tie rule, the odometry integration against OdometryAccumulator, and the goal's
// nearest node and the waypoint against GoalPlanner.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/messages.hpp"
#include "common.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/ratslam/opencl/device_blocks.hpp"
#endif

using namespace adequa;
using namespace adequa::ratslam;
using namespace adequa::ratslam::testing;

#ifdef ADEQUA_HAVE_OPENCL
using namespace adequa::ratslam::opencl;

namespace {

struct MapUpdateFixture : OpenClUnitFixture {};

// A RatSLAM-like map: a chain of n nodes (each linked to the previous one) plus `closures`
// links between random earlier nodes, link times uniform in (0.05, 5) s — real-valued, so every
// shortest path is unique with probability 1. With `split`, the last third of the nodes forms a
// second chain with no link to the first (unreachable from node 0).
struct RandomMap {
  std::vector<Experience> nodes;
  std::vector<Link> links;
};
RandomMap random_map(std::size_t n, std::size_t closures, std::uint32_t seed, bool split = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> t(0.05, 5.0), step(-0.3, 0.3);
  RandomMap m;
  double x = 0, y = 0, th = 0;
  const std::size_t second = split ? 2 * n / 3 : n;
  for (std::size_t i = 0; i < n; ++i) {
    th += step(rng);
    x += 0.15 * std::cos(th);
    y += 0.15 * std::sin(th);
    m.nodes.push_back(Experience{x, y, th, std::uint32_t(i), std::int64_t(i)});
    if (i > 0 && i != second) m.links.push_back(Link{std::uint32_t(i - 1), std::uint32_t(i), 0.15, 0, 0, t(rng)});
  }
  for (std::size_t k = 0; k < closures && n > 2; ++k) {
    const std::size_t hi = split ? second : n;
    std::uniform_int_distribution<std::size_t> pick(0, hi - 1);
    const std::size_t a = pick(rng), b = pick(rng);
    if (a == b) continue;
    m.links.push_back(Link{std::uint32_t(a), std::uint32_t(b), 1.0, 0, 0, t(rng)});
  }
  return m;
}

MapView view(const RandomMap& m, std::uint32_t current = 0) { return MapView{m.nodes, m.links, current}; }

bool unreachable(double d) { return !std::isfinite(d) || d == std::numeric_limits<double>::max(); }

void expect_same_paths(MapUpdateDevice& dev, const RandomMap& m, std::uint32_t source, const std::string& what) {
  std::vector<double> cd, dd;
  std::vector<std::int64_t> cp, dp;
  GoalPlanner::shortest_paths(view(m), source, cd, cp);
  const int iterations = dev.shortest_paths(source);
  dev.read_paths(dd, dp);
  ASSERT_EQ(dd.size(), cd.size()) << what;
  EXPECT_GE(iterations, 1) << what;
  std::size_t exact = 0, reached = 0;
  for (std::size_t i = 0; i < cd.size(); ++i) {
    if (unreachable(cd[i])) {
      EXPECT_TRUE(unreachable(dd[i])) << what << " node " << i;
      EXPECT_EQ(dp[i], -1) << what << " node " << i;
      continue;
    }
    ++reached;
    EXPECT_LE(std::fabs(dd[i] - cd[i]), 1e-9 * std::max(1.0, cd[i])) << what << " node " << i;
    exact += dd[i] == cd[i];
    ASSERT_EQ(dp[i], cp[i]) << what << " predecessor of node " << i;
  }
  // Same tree, so the same sums in the same order: the same bits.
  EXPECT_EQ(exact, reached) << what;
}

}  // namespace

TEST_F(MapUpdateFixture, ShortestPathsAreDijkstrasOnRandomGraphs) {
  MapUpdateDevice dev(*u, ExperienceMapParams{}, Behaviour{});
  struct Case {
    std::size_t n, closures;
    bool split;
  };
  const Case cases[] = {{1, 0, false}, {2, 0, false}, {12, 4, false}, {150, 20, false}, {400, 60, true}, {1500, 120, false}};
  std::uint32_t seed = 11;
  for (const Case& c : cases) {
    const RandomMap m = random_map(c.n, c.closures, seed++, c.split);
    dev.load_graph(m.nodes.size(), m.links);
    for (std::size_t limit : {std::size_t(16 * 256), std::size_t(0)}) {  // one work group, then the multi-launch search
      dev.set_single_group_limit(limit);
      const std::uint32_t sources[] = {0, std::uint32_t(c.n / 2), std::uint32_t(c.n - 1)};
      for (std::uint32_t s : sources)
        expect_same_paths(dev, m, s, "n=" + std::to_string(c.n) + " limit=" + std::to_string(limit) + " source=" + std::to_string(s));
    }
  }
}

TEST_F(MapUpdateFixture, GraphGrowsIncrementallyFromTheDeviceSnapshot) {
  // The block's path: links read from a device Link array, only the appended ones each time.
  MapUpdateDevice dev(*u, ExperienceMapParams{}, Behaviour{});
  const RandomMap full = random_map(300, 40, 7);
  DeviceArray links;
  links.reserve(*u, full.links.size() * sizeof(Link));
  write_bytes(*u, links.mem(), 0, full.links.size() * sizeof(Link), full.links.data());
  for (std::size_t nl : {std::size_t(50), std::size_t(200), full.links.size()}) {
    RandomMap part;
    part.links.assign(full.links.begin(), full.links.begin() + std::ptrdiff_t(nl));
    std::size_t n = 0;
    for (const Link& l : part.links) n = std::max<std::size_t>(n, std::max(l.from, l.to) + 1);
    part.nodes.assign(full.nodes.begin(), full.nodes.begin() + std::ptrdiff_t(n));
    dev.update_graph(links.mem(), nl, n);
    EXPECT_EQ(dev.graph_links(), nl);
    expect_same_paths(dev, part, std::uint32_t(n - 1), "links=" + std::to_string(nl));
  }
}

TEST_F(MapUpdateFixture, TiesKeepTheLowerPredecessor) {
  // Node 3 is 2 s from node 0 both through node 1 and through node 2 (exact binary values, so
  // the two sums are equal): the tie rule takes the lower id, 1, in whatever order the links come.
  MapUpdateDevice dev(*u, ExperienceMapParams{}, Behaviour{});
  for (bool reversed : {false, true}) {
    std::vector<Link> ln = {{0, 1, 0, 0, 0, 1.0}, {0, 2, 0, 0, 0, 1.0}, {1, 3, 0, 0, 0, 1.0}, {2, 3, 0, 0, 0, 1.0}, {3, 4, 0, 0, 0, 0.5}};
    if (reversed) std::reverse(ln.begin(), ln.end());
    for (std::size_t limit : {std::size_t(16 * 256), std::size_t(0)}) {
      dev.set_single_group_limit(limit);
      dev.load_graph(5, ln);
      dev.shortest_paths(0);
      std::vector<double> d;
      std::vector<std::int64_t> p;
      dev.read_paths(d, p);
      EXPECT_EQ(d[3], 2.0);
      EXPECT_EQ(p[3], 1) << "reversed=" << reversed << " limit=" << limit;
      EXPECT_EQ(p[4], 3);
      EXPECT_EQ(d[4], 2.5);
      EXPECT_EQ(p[0], -1);
      // The cpu's Dijkstra finds the same distances (its predecessor at a tie is its own choice).
      std::vector<double> cd;
      std::vector<std::int64_t> cp;
      std::vector<Experience> nodes(5);
      GoalPlanner::shortest_paths(MapView{nodes, ln, 0}, 0, cd, cp);
      for (int i = 0; i < 5; ++i) EXPECT_EQ(d[std::size_t(i)], cd[std::size_t(i)]) << i;
    }
  }
}

TEST_F(MapUpdateFixture, IntegrationFollowsTheAccumulator) {
  // §4.1 on the device against OdometryAccumulator over random steps and SET resets. The device's
  // cos/sin may differ from the host's in the last bits: the tolerance is 1e-12 (m, rad, s).
  ExperienceMapParams p;
  MapUpdateDevice dev(*u, p, Behaviour{});
  OdometryAccumulator acc(p, Behaviour{});
  DeviceArray odom, state, am, pm;
  odom.reserve(*u, sizeof(OdomMsg));
  state.reserve(*u, sizeof(MapStateMsg));
  am.reserve(*u, sizeof(AccumulatedMsg));
  pm.reserve(*u, sizeof(PoseMsg));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> v(0, 2), w(-1.5, 1.5), dt(0.02, 0.2), phi(-3.1, 3.1);
  double worst = 0;
  int identical = 0;
  const int steps = 400;
  for (int s = 0; s < steps; ++s) {
    OdomMsg o{v(rng), w(rng), dt(rng), s % 37 == 5 ? 0 : 1, 0};  // a few invalid steps
    MapStateMsg st;
    const bool with_state = s > 0;
    if (s % 9 == 3) {
      st.reset = 1;
      st.reset_phi = phi(rng);
      st.reset_time = s % 2;
    }
    if (with_state) acc.apply(AccumulatorReset{st.reset != 0, st.reset_phi, st.reset_time != 0});
    if (o.valid) acc.integrate(o.v, o.omega, o.dt);
    write_bytes(*u, odom.mem(), 0, sizeof o, &o);
    write_bytes(*u, state.mem(), 0, sizeof st, &st);
    dev.enqueue_integrate(odom.mem(), with_state ? state.mem() : nullptr, am.mem(), pm.mem());
    AccumulatedMsg a;
    PoseMsg q;
    read_bytes(*u, am.mem(), 0, sizeof a, &a);
    read_bytes(*u, pm.mem(), 0, sizeof q, &q);
    const Accumulated& h = acc.accumulated();
    const double d = std::max({std::fabs(a.dx - h.dx), std::fabs(a.dy - h.dy), std::fabs(a.phi - h.phi), std::fabs(q.x - acc.x()),
                               std::fabs(q.y - acc.y()), std::fabs(q.th - acc.th())});
    worst = std::max(worst, d);
    identical += d == 0;
    ASSERT_EQ(a.tau, h.tau) << s;  // sums of dt only: the same bits
    ASSERT_EQ(q.time, acc.time()) << s;
    ASSERT_LE(d, 1e-12) << "step " << s;
  }
  std::printf("[ info ] FB4 integration on the device: %d of %d steps bit-identical, max difference %.3g\n", identical, steps, worst);
}

TEST_F(MapUpdateFixture, GoalAndWaypointAreTheCpuPlanners) {
  // add_goal's nearest node and the waypoint of §4.5 on a random map, against GoalPlanner.
  MapUpdateDevice dev(*u, ExperienceMapParams{}, Behaviour{});
  const RandomMap m = random_map(200, 25, 21);
  DeviceArray nodes, links, nav;
  nodes.reserve(*u, m.nodes.size() * sizeof(Experience));
  links.reserve(*u, m.links.size() * sizeof(Link));
  nav.reserve(*u, sizeof(NavMsg));
  write_bytes(*u, nodes.mem(), 0, m.nodes.size() * sizeof(Experience), m.nodes.data());
  write_bytes(*u, links.mem(), 0, m.links.size() * sizeof(Link), m.links.data());
  dev.update_graph(links.mem(), m.links.size(), m.nodes.size());
  int checked = 0, near_waypoints = 0;
  for (std::uint32_t goal : {5u, 60u, 100u, 150u, 199u})
    for (std::uint32_t current : {0u, 3u, 99u, 120u, 198u}) {
      GoalPlanner cpu;
      ASSERT_TRUE(cpu.add_goal(view(m, current), m.nodes[goal].x, m.nodes[goal].y));
      const std::int64_t g = dev.nearest(nodes.mem(), m.nodes.size(), goal);
      cpu.update(view(m, current), 0.0);
      const NavigationState& s = cpu.state();
      if (s.reached) {  // the current node is the goal, or within 0.1 m of it: nothing to plan
        EXPECT_EQ(g, std::int64_t(goal));
        continue;
      }
      ASSERT_EQ(s.goal, g) << goal;
      dev.shortest_paths(current);
      dev.enqueue_waypoint(nodes.mem(), m.nodes.size(), m.nodes.size(), std::uint32_t(g), current, nav.mem());
      NavMsg n;
      read_bytes(*u, nav.mem(), 0, sizeof n, &n);
      EXPECT_EQ(n.waypoint, s.waypoint) << "goal " << goal << " current " << current;
      EXPECT_NEAR(n.subgoal_distance, s.subgoal_distance, 1e-12);
      EXPECT_NEAR(n.subgoal_bearing, s.subgoal_bearing, 1e-12);
      ++checked;
      near_waypoints += s.subgoal_distance < GoalPlanner::kWaypointRadius;
    }
  EXPECT_GE(checked, 20);
  EXPECT_GT(near_waypoints, 0) << "some waypoints must come from the 0.2 m rule";
  // A node at the same position as the target but with a lower id wins, as in add_goal.
  std::vector<Experience> dup = m.nodes;
  dup[10].x = dup[150].x;
  dup[10].y = dup[150].y;
  DeviceArray dn;
  dn.reserve(*u, dup.size() * sizeof(Experience));
  write_bytes(*u, dn.mem(), 0, dup.size() * sizeof(Experience), dup.data());
  GoalPlanner cpu;
  ASSERT_TRUE(cpu.add_goal(MapView{dup, m.links, 0}, dup[150].x, dup[150].y));
  cpu.update(MapView{dup, m.links, 0}, 0.0);
  EXPECT_EQ(cpu.state().goal, 10);
  EXPECT_EQ(dev.nearest(dn.mem(), dup.size(), 150), 10);
}

#endif
