// FB4/FB5 oracles: relaxation with correction 0.5 zeroes a single link's residual, node and edge
// creation from the accumulated odometry, the first-SET and link-time quirks, path planning, the
// similarity alignment; and the scanline visual odometry recovering a known column shift.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "algorithms/ratslam/alignment.hpp"
#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/visual_odometry.hpp"

namespace adequa::ratslam {
namespace {
constexpr double kPi = std::numbers::pi;

double wrap_pi(double a) { return std::remainder(a, 2 * kPi); }

TEST(RatslamExperienceMap, RelaxationHalfCorrectionZeroesOneLink) {
  ExperienceMapParams p;
  p.correction = 0.5;
  p.loops = 1;
  ExperienceMap m(p, Behaviour{});
  m.add_experience({0, 0, 0.3});
  m.add_experience({2.5, 1.7, 1.1});
  // The link says: 'to' is 2 m ahead at heading 0.3 + 0.2, and turned by f = 0.8 (consistent
  // with the nodes' headings, so the heading update leaves the position residual at 0).
  m.add_link({0, 1, 2.0, 0.2, 0.8, 1.0});
  m.relax();
  const auto& e = m.experiences();
  const double px = e[0].x + 2.0 * std::cos(e[0].th + 0.2), py = e[0].y + 2.0 * std::sin(e[0].th + 0.2);
  EXPECT_NEAR(e[1].x - px, 0, 1e-12);
  EXPECT_NEAR(e[1].y - py, 0, 1e-12);
  EXPECT_NEAR(wrap_pi(e[1].th - (e[0].th + 0.8)), 0, 1e-12);
  // Both ends moved by half the residual in opposite directions (the midpoint is kept).
  EXPECT_NEAR(e[0].x + e[1].x, 2.5, 1e-12);
  EXPECT_NEAR(e[0].y + e[1].y, 1.7, 1e-12);
  // A heading residual is split in half between the two ends.
  ExperienceMap h(p, Behaviour{});
  h.add_experience({0, 0, 0.0});
  h.add_experience({1, 0, 0.5});
  h.add_link({0, 1, 1.0, 0.0, 0.1, 1.0});
  h.relax();
  EXPECT_NEAR(h.experiences()[0].th, 0.2, 1e-12);
  EXPECT_NEAR(h.experiences()[1].th, 0.3, 1e-12);
  EXPECT_NEAR(wrap_pi(h.experiences()[1].th - (h.experiences()[0].th + 0.1)), 0, 1e-12);
}

TEST(RatslamExperienceMap, NodesEdgesAndQuirks) {
  for (int compat = 0; compat < 2; ++compat) {
    ExperienceMapParams p;
    p.loops = 0;
    Behaviour b{compat == 1};
    ExperienceMap m(p, b);
    OdometryAccumulator acc(p, b);  // initial heading 90°
    acc.integrate(1.0, 0, 1.0);     // 1 m along +y before the first experience
    ActionResult create{Action::CreateNode, 0, 0, 7, 0};
    AccumulatorReset r = m.process(create, acc.accumulated(), 1);
    ASSERT_EQ(m.experiences().size(), 1u);
    EXPECT_NEAR(m.experiences()[0].y, 1.0, 1e-12);
    EXPECT_EQ(m.experiences()[0].vt, 7u);
    // §8.10: the reference's SET to the first node returns early, so the accumulator keeps the
    // first metre and the next node double-counts it.
    EXPECT_EQ(r.reset, compat == 0);
    acc.apply(r);
    acc.integrate(2.0, 0, 1.0);
    r = m.process({Action::CreateNode, 0, 1, 8, 0}, acc.accumulated(), 2);
    EXPECT_NEAR(m.experiences()[1].y, compat ? 4.0 : 3.0, 1e-12);
    ASSERT_EQ(m.links().size(), 1u);
    EXPECT_NEAR(m.links()[0].d, compat ? 3.0 : 2.0, 1e-12);
    // §8.9: link time is cumulative in the reference, the traversal time when fixed.
    EXPECT_NEAR(m.links()[0].t, compat ? 2.0 : 1.0, 1e-12);
    acc.apply(r);
    acc.integrate(1.0, 0, 1.0);
    r = m.process({Action::CreateNode, 1, 2, 9, 0}, acc.accumulated(), 3);
    acc.apply(r);
    // An edge 1 → 0 is no loop closure: a link already joins them (in the other direction).
    m.process({Action::CreateEdge, 2, 1, 8, 0}, acc.accumulated(), 3);
    EXPECT_EQ(m.links().size(), 2u);
    EXPECT_EQ(m.loop_closures(), 0u);
    // An edge back to node 0 after turning around: a loop closure; a second one is not duplicated.
    acc.integrate(0, kPi, 1.0);
    acc.integrate(2.0, 0, 1.0);
    r = m.process({Action::CreateEdge, 2, 0, 7, 0}, acc.accumulated(), 3);
    EXPECT_EQ(m.links().size(), 3u);
    EXPECT_EQ(m.loop_closures(), 1u);
    EXPECT_EQ(m.current(), 0u);
    EXPECT_TRUE(r.reset);
    EXPECT_NEAR(r.phi, m.experiences()[0].th, 1e-12);
    m.process({Action::CreateEdge, 2, 0, 7, 0}, acc.accumulated(), 4);
    EXPECT_EQ(m.links().size(), 3u);
    EXPECT_EQ(m.loop_closures(), 1u);
  }
}

TEST(RatslamExperienceMap, RelaxOnlyOnActionFramesInCompat) {
  for (int compat = 0; compat < 2; ++compat) {
    ExperienceMapParams p;
    p.loops = 1;
    ExperienceMap m(p, Behaviour{compat == 1});
    m.add_experience({0, 0, 0});
    m.add_experience({1.5, 0, 0});
    m.add_link({0, 1, 1.0, 0, 0, 1});
    m.process({Action::None, 0, 0, 0, 0}, {}, 0);
    EXPECT_NEAR(m.experiences()[1].x, compat ? 1.5 : 1.25, 1e-12);
  }
}

// The default behaviour's relaxation: the same passes as relax() while the map moves, nothing
// once it has settled, and passes again when a link that does not fit is added.
TEST(RatslamExperienceMap, RelaxWhileMovingFollowsWhatChanged) {
  ExperienceMapParams p;
  p.loops = 100;
  auto square = [&](Behaviour b) {
    ExperienceMap m(p, b);
    // A square walked with a 0.3 m closure error: 0 → 1 → 2 → 3 → 0.
    m.add_experience({0, 0, 0});
    m.add_experience({10, 0.1, kPi / 2});
    m.add_experience({10.2, 10, kPi});
    m.add_experience({0.3, 10.1, -kPi / 2});
    for (std::uint32_t i = 0; i < 4; ++i) m.add_link({i, (i + 1) % 4, 10, 0, kPi / 2, 1});
    return m;
  };
  ExperienceMap a = square(Behaviour{}), b = square(Behaviour{});
  const int passes = a.relax_while_moving();
  EXPECT_GT(passes, 1);
  EXPECT_LE(passes, p.loops);
  // The same number of plain passes gives the same bits.
  ExperienceMapParams q = p;
  q.loops = passes;
  ExperienceMap c(q, Behaviour{});
  c.add_experience({0, 0, 0});
  c.add_experience({10, 0.1, kPi / 2});
  c.add_experience({10.2, 10, kPi});
  c.add_experience({0.3, 10.1, -kPi / 2});
  for (std::uint32_t i = 0; i < 4; ++i) c.add_link({i, (i + 1) % 4, 10, 0, kPi / 2, 1});
  c.relax();
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a.experiences()[i].x, c.experiences()[i].x);
    EXPECT_EQ(a.experiences()[i].th, c.experiences()[i].th);
  }
  if (passes < p.loops) {
    EXPECT_TRUE(a.settled());
    // Settled: the full exp_loops passes end within a few tolerances of it.
    b.relax();
    for (std::size_t i = 0; i < 4; ++i) {
      EXPECT_NEAR(a.experiences()[i].x, b.experiences()[i].x, 100 * ExperienceMap::kRelaxTolerance);
      EXPECT_NEAR(a.experiences()[i].y, b.experiences()[i].y, 100 * ExperienceMap::kRelaxTolerance);
    }
    // Nothing new: no pass at all.
    EXPECT_EQ(a.relax_while_moving(), 0);
    // A node placed by the odometry of its own link fits it: still nothing to do.
    const Experience& e3 = a.experiences()[3];
    a.add_experience({e3.x + 2 * std::cos(e3.th + 0.1), e3.y + 2 * std::sin(e3.th + 0.1), e3.th + 0.2});
    a.add_link({3, 4, 2, 0.1, 0.2, 1});
    EXPECT_EQ(a.relax_while_moving(), 0);
    // A loop-closing link that does not fit (1 m off): passes again.
    a.add_link({4, 1, 5, 0, 0, 1});
    EXPECT_GT(a.relax_while_moving(), 1);
  }
}

MapView view_of(const std::vector<Experience>& n, const std::vector<Link>& l, std::uint32_t cur) {
  return {std::span<const Experience>(n), std::span<const Link>(l), cur};
}

TEST(RatslamGoalPlanner, DijkstraWaypointAndGoalHandling) {
  // A square 0-1-2-3 with a cheap detour 0-4-2.
  std::vector<Experience> n = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 0}};
  std::vector<Link> l = {{0, 1, 1, 0, 0, 5}, {1, 2, 1, 0, 0, 5}, {2, 3, 1, 0, 0, 1}, {3, 0, 1, 0, 0, 1}, {0, 4, 1, 0, 0, 2},
                         {4, 2, 1, 0, 0, 2}};
  std::vector<double> dist;
  std::vector<std::int64_t> pred;
  GoalPlanner::shortest_paths(view_of(n, l, 0), 0, dist, pred);
  EXPECT_EQ(dist[2], 2.0);  // via 3 (1 + 1), not via 1 (10) or 4 (4)
  EXPECT_EQ(pred[2], 3);
  EXPECT_EQ(pred[0], -1);
  GoalPlanner g;
  EXPECT_FALSE(g.add_goal(view_of(n, l, 0), 5, 5));  // no experience within 0.1 m
  EXPECT_TRUE(g.add_goal(view_of(n, l, 0), 1.05, 1.0));
  g.update(view_of(n, l, 0), 0.0);
  EXPECT_EQ(g.state().goal, 2);
  EXPECT_EQ(g.state().waypoint, 3);  // the next node on the path
  EXPECT_NEAR(g.state().subgoal_distance, 1.0, 1e-12);
  EXPECT_NEAR(g.state().subgoal_bearing, kPi / 2, 1e-12);
  g.update(view_of(n, l, 2), 1.0);  // arrived
  EXPECT_EQ(g.state().reached, 1u);
  EXPECT_EQ(g.pending(), 0u);
  // Timeout: planned cost 2 s, still away at t = 3 s.
  EXPECT_TRUE(g.add_goal(view_of(n, l, 0), 1, 1));
  g.update(view_of(n, l, 0), 0.5);
  g.update(view_of(n, l, 0), 3.0);
  EXPECT_EQ(g.state().timed_out, 1u);
  // Unreachable: a node without links.
  n.push_back({5, 5, 0});
  EXPECT_TRUE(g.add_goal(view_of(n, l, 0), 5, 5));
  g.update(view_of(n, l, 0), 4.0);
  EXPECT_EQ(g.state().unreachable, 1u);
}

TEST(RatslamAlignment, RecoversSimilarity) {
  std::vector<Eigen::Vector2d> a, b;
  Similarity2D truth;
  truth.scale = 1.7;
  truth.rotation = 0.6;
  truth.translation = {3, -2};
  for (int i = 0; i < 20; ++i) {
    a.emplace_back(std::cos(i * 0.5) * i, std::sin(i * 0.3) * 2);
    b.push_back(truth.apply(a.back()));
  }
  Similarity2D fit;
  EXPECT_NEAR(aligned_rmse(a, b, &fit), 0, 1e-9);
  EXPECT_NEAR(fit.scale, 1.7, 1e-9);
  EXPECT_NEAR(fit.rotation, 0.6, 1e-9);
  EXPECT_NEAR(fit.translation.x(), 3, 1e-9);
  b[3].x() += 1;  // one outlier of 1 m over 20 points
  EXPECT_GT(aligned_rmse(a, b), 0.1);
}

// ---------------------------------------------------------------------------------------------

TEST(RatslamVisualOdometry, RecoversKnownColumnShift) {
  VisualOdometryParams p;
  p.rot_x_min = 100;
  p.rot_x_max = 300;
  p.trans_x_min = 100;
  p.trans_x_max = 300;
  p.camera_fov_deg = 40;
  p.camera_hz = 10;
  const int W = 400, H = 20;
  auto scene = [](int x) { return std::uint8_t(128 + 60 * std::sin(x * 0.21) + 40 * std::sin(x * 0.057 + 1)); };
  for (int shift : {0, 7, -12, 25, -39}) {
    VisualOdometry vo(p, Behaviour{});
    std::vector<std::uint8_t> a(W * H), b(W * H);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        a[y * W + x] = scene(x + 60);
        b[y * W + x] = scene(x + 60 - shift);  // the content moved right by `shift` columns
      }
    EXPECT_FALSE(vo.process(a.data(), W, H, W).valid);  // the first image only primes
    VisualOdometry::Output o = vo.process(b.data(), W, H, W);
    ASSERT_TRUE(o.valid);
    EXPECT_NEAR(o.omega, shift * (40.0 / W) * 10 * kPi / 180, 1e-12) << "shift " << shift;
    EXPECT_NEAR(o.v, 0, 1e-12);  // a pure shift leaves no residual: no speed
  }
  // Profile match by itself: first strict minimum, zero shift for identical profiles.
  std::vector<double> prof(100);
  for (int i = 0; i < 100; ++i) prof[i] = std::sin(i * 0.3);
  EXPECT_EQ(VisualOdometry::best_shift(prof, prof, 40).shift, 0);
  // A brightness change gives a residual: the speed proxy, capped at vtrans_max.
  VisualOdometry vo(p, Behaviour{});
  std::vector<std::uint8_t> a(W * H, 100), b(W * H, 110);
  vo.process(a.data(), W, H, W);
  EXPECT_NEAR(vo.process(b.data(), W, H, W).v, std::min(10.0 / 255 * 100, 20.0), 1e-9);
}

}  // namespace
}  // namespace adequa::ratslam
