// FB5's direct relaxation (ExperienceMap::relax_to_fixed_point, the default behaviour): it must
// land where the §4.3 Gauss–Seidel passes converge to — on random maps with inconsistent loops,
// headings across ±π, several components and corrections other than 0.5 — keep every
// component's centroid, zero a single link's residual like one pass with c = 0.5, and be what
// settle() (the default frame path) does only when the map needs it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "algorithms/ratslam/experience_map.hpp"

namespace adequa::ratslam {
namespace {
constexpr double kPi = std::numbers::pi;
double wrap(double a) { return std::remainder(a, 2 * kPi); }

// Largest difference between two maps' poses (headings modulo 2π).
double max_difference(const ExperienceMap& a, const ExperienceMap& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.experiences().size(); ++i) {
    const Experience &p = a.experiences()[i], &q = b.experiences()[i];
    d = std::max({d, std::fabs(p.x - q.x), std::fabs(p.y - q.y), std::fabs(wrap(p.th - q.th))});
  }
  return d;
}

// Gauss–Seidel passes until a pass moves nothing by more than 1e-13 (to convergence, far below
// the 1e-6 the default stops at); the number of passes, or −1 when it did not get there.
int relax_to_convergence(ExperienceMap& m, int max_passes) {
  for (int pass = 1; pass <= max_passes; ++pass) {
    const std::vector<Experience> before = m.experiences();
    m.relax_pass();
    double moved = 0;
    for (std::size_t i = 0; i < before.size(); ++i)
      moved = std::max({moved, std::fabs(m.experiences()[i].x - before[i].x), std::fabs(m.experiences()[i].y - before[i].y),
                        std::fabs(wrap(m.experiences()[i].th - before[i].th))});
    if (moved <= 1e-13) return pass;
  }
  return -1;
}

// A robot's walk: n nodes whose links come from noisy odometry between true poses (so even the
// tree disagrees with the node poses), branches after "SETs" to an earlier node, `loops`
// closures with a 0.3 m / 0.05 rad mismatch, and a second component of `extra` nodes.
ExperienceMap random_map(unsigned seed, std::size_t n, std::size_t loops, std::size_t extra, double c) {
  ExperienceMapParams p;
  p.correction = c;
  p.loops = 100;
  ExperienceMap m(p, Behaviour{});
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Experience> truth;
  auto link = [&](std::uint32_t from, std::uint32_t to, double pos_noise, double th_noise) {
    const Experience &a = truth[from], &b = truth[to];
    const double dx = b.x - a.x + pos_noise * g(rng), dy = b.y - a.y + pos_noise * g(rng);
    m.add_link({from, to, std::hypot(dx, dy), wrap(std::atan2(dy, dx) - a.th), wrap(b.th - a.th + th_noise * g(rng)), 1});
  };
  auto walk = [&](std::size_t count, double x0, double y0) {
    const std::uint32_t first = std::uint32_t(truth.size());
    Experience e{x0, y0, kPi * (2 * u(rng) - 1), 0, 0};
    std::uint32_t current = first;
    for (std::size_t i = 0; i < count; ++i) {
      if (i > 0) {
        const Experience& from = truth[current];
        const double th = wrap(from.th + 0.6 * g(rng)), step = 1 + u(rng);
        e = {from.x + step * std::cos(th), from.y + step * std::sin(th), th, 0, 0};
      }
      truth.push_back(e);
      // Poses off the truth by a few centimetres and a few hundredths of a radian.
      m.add_experience({e.x + 0.05 * g(rng), e.y + 0.05 * g(rng), wrap(e.th + 0.02 * g(rng)), 0, 0});
      const std::uint32_t id = std::uint32_t(truth.size() - 1);
      if (i > 0) link(current, id, 0.02, 0.01);
      // Mostly on from the newest node; sometimes from an earlier one (after a SET).
      current = u(rng) < 0.8 ? id : first + std::uint32_t(u(rng) * double(i + 1));
    }
    return first;
  };
  const std::uint32_t first = walk(n, 0, 0);
  for (std::size_t k = 0; k < loops; ++k) {
    std::uint32_t a = first + std::uint32_t(u(rng) * double(n)), b = first + std::uint32_t(u(rng) * double(n));
    if (a == b) b = first + (b + 1 - first) % std::uint32_t(n);
    link(a, b, 0.3, 0.05);
  }
  if (extra > 0) {
    const std::uint32_t e = walk(extra, 100, 0);
    link(e + std::uint32_t(extra) - 1, e, 0.3, 0.05);  // one inconsistent loop there too
  }
  return m;
}

// The acceptance tolerance between the direct fixed point and the converged passes: 1e-6 m / rad
// (the default's settling tolerance). Measured differences are ~1e-12.
constexpr double kFixedPointTolerance = 1e-6;

TEST(RatslamRelaxation, DirectEqualsGaussSeidelRunToConvergence) {
  int cases = 0;
  double worst = 0;
  for (double c : {0.5, 0.3, 0.8}) {
    for (unsigned seed = 1; seed <= 6; ++seed) {
      SCOPED_TRACE("c " + std::to_string(c) + " seed " + std::to_string(seed));
      const std::size_t n = 20 + 5 * seed, loops = 1 + seed % 4, extra = seed % 2 ? 6 : 0;
      ExperienceMap direct = random_map(seed, n, loops, extra, c), passes = direct;
      const std::vector<Experience> start = direct.experiences();
      ASSERT_TRUE(direct.relax_to_fixed_point());
      const int k = relax_to_convergence(passes, 200000);
      ASSERT_GT(k, 0) << "the passes did not converge";
      const double d = max_difference(direct, passes);
      EXPECT_LE(d, kFixedPointTolerance) << "after " << k << " passes";
      worst = std::max(worst, d);
      // The map did move: the loops disagree with the odometry.
      double moved = 0;
      for (std::size_t i = 0; i < start.size(); ++i)
        moved = std::max(moved, std::hypot(direct.experiences()[i].x - start[i].x, direct.experiences()[i].y - start[i].y));
      EXPECT_GT(moved, 0.01);
      ++cases;
    }
  }
  EXPECT_EQ(cases, 18);
  std::printf("[ info ] direct vs converged passes: max pose difference %.3g over %d maps\n", worst, cases);
}

TEST(RatslamRelaxation, LargeHeadingMismatchesAcrossPi) {
  // A square whose closing link disagrees in heading by up to 2.8 rad (residuals near ±π, node
  // headings on both sides of ±π): the direct solve still lands where the passes converge.
  for (double mu : {1.0, 2.0, 2.8, -2.8}) {
    SCOPED_TRACE("mismatch " + std::to_string(mu));
    ExperienceMapParams p;
    p.loops = 100;
    ExperienceMap m(p, Behaviour{});
    for (int i = 0; i < 4; ++i) {
      const double a = kPi / 2 * i + kPi / 4;
      m.add_experience({10 * std::cos(a), 10 * std::sin(a), wrap(a + kPi / 2 + 0.9), 0, 0});
    }
    for (std::uint32_t i = 0; i < 4; ++i) m.add_link({i, (i + 1) % 4, 14.142 + 0.1 * i, -kPi / 4, kPi / 2 + (i == 3 ? mu : 0), 1});
    ExperienceMap passes = m;
    ASSERT_TRUE(m.relax_to_fixed_point());
    ASSERT_GT(relax_to_convergence(passes, 200000), 0);
    EXPECT_LE(max_difference(m, passes), kFixedPointTolerance);
  }
}

TEST(RatslamRelaxation, DirectKeepsEveryComponentsCentroid) {
  ExperienceMap m = random_map(9, 40, 3, 8, 0.5);
  const std::vector<Experience> before = m.experiences();
  ASSERT_TRUE(m.relax_to_fixed_point());
  // Components: nodes 0..39 and 40..47.
  for (auto [lo, hi] : {std::pair<std::size_t, std::size_t>{0, 40}, {40, 48}}) {
    double sx0 = 0, sy0 = 0, st0 = 0, sx = 0, sy = 0, st = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      sx0 += before[i].x, sy0 += before[i].y, st0 += before[i].th;
      sx += m.experiences()[i].x, sy += m.experiences()[i].y, st += m.experiences()[i].th;
    }
    EXPECT_NEAR(sx, sx0, 1e-9);
    EXPECT_NEAR(sy, sy0, 1e-9);
    EXPECT_NEAR(wrap(st - st0), 0, 1e-9);  // each update moves two headings by ±c·δθ (then wraps)
  }
}

TEST(RatslamRelaxation, SingleLinkHalfCorrectionBothPaths) {
  // One link 2 m ahead at heading 0.3 + 0.2, turned by 0.8: one pass with c = 0.5 satisfies it
  // exactly (ratslam.md §9's oracle), moving both ends by half; the direct solve gives that point.
  ExperienceMapParams p;
  p.correction = 0.5;
  p.loops = 1;
  for (int direct = 0; direct < 2; ++direct) {
    SCOPED_TRACE(direct ? "direct" : "one pass");
    ExperienceMap m(p, Behaviour{});
    m.add_experience({0, 0, 0.3, 0, 0});
    m.add_experience({2.5, 1.7, 1.1, 0, 0});
    m.add_link({0, 1, 2.0, 0.2, 0.8, 1.0});
    if (direct) ASSERT_TRUE(m.relax_to_fixed_point());
    else m.relax();
    const auto& e = m.experiences();
    EXPECT_NEAR(e[1].x - (e[0].x + 2.0 * std::cos(e[0].th + 0.2)), 0, 1e-12);
    EXPECT_NEAR(e[1].y - (e[0].y + 2.0 * std::sin(e[0].th + 0.2)), 0, 1e-12);
    EXPECT_NEAR(wrap(e[1].th - (e[0].th + 0.8)), 0, 1e-12);
    EXPECT_NEAR(e[0].x + e[1].x, 2.5, 1e-12);
    EXPECT_NEAR(e[0].y + e[1].y, 1.7, 1e-12);
  }
}

TEST(RatslamRelaxation, FixedPointIsThePassesCycleNotLeastSquares) {
  // A triangle 0 → 1 → 2 and 0 → 2 whose odometry disagrees by 0.3 m along x. Least squares would
  // spread 0.1 m over each link; the passes' fixed point (c = 0.5) ends every pass with the last
  // link in pass order (0 → 2 comes second: node 0's links are swept first, in creation order,
  // so 1 → 2 is last) satisfied and the others not.
  ExperienceMapParams p;
  p.correction = 0.5;
  p.loops = 100;
  ExperienceMap m(p, Behaviour{});
  m.add_experience({0, 0, 0, 0, 0});
  m.add_experience({1, 0, 0, 0, 0});
  m.add_experience({2, 0, 0, 0, 0});
  m.add_link({0, 1, 1.0, 0, 0, 1});
  m.add_link({1, 2, 1.0, 0, 0, 1});
  m.add_link({0, 2, 2.3, 0, 0, 1});
  ExperienceMap passes = m;
  ASSERT_TRUE(m.relax_to_fixed_point());
  ASSERT_GT(relax_to_convergence(passes, 100000), 0);
  EXPECT_LE(max_difference(m, passes), 1e-9);
  const auto& e = m.experiences();
  const double r01 = e[1].x - e[0].x - 1.0, r12 = e[2].x - e[1].x - 1.0, r02 = e[2].x - e[0].x - 2.3;
  EXPECT_NEAR(r12, 0, 1e-12);
  EXPECT_GT(std::fabs(r01), 0.05);
  EXPECT_GT(std::fabs(r02), 0.05);
  EXPECT_NEAR(e[0].x + e[1].x + e[2].x, 3.0, 1e-12);
}

TEST(RatslamRelaxation, SettleSolvesOnlyWhenTheMapNeedsIt) {
  ExperienceMapParams p;
  p.loops = 100;
  ExperienceMap m(p, Behaviour{});
  // A square walked with a 0.3 m closure error (links in creation order).
  m.add_experience({0, 0, 0, 0, 0});
  m.add_experience({10, 0.1, kPi / 2, 0, 0});
  m.add_experience({10.2, 10, kPi, 0, 0});
  m.add_experience({0.3, 10.1, -kPi / 2, 0, 0});
  for (std::uint32_t i = 0; i < 4; ++i) m.add_link({i, (i + 1) % 4, 10, 0, kPi / 2, 1});
  ExperienceMap passes = m;
  EXPECT_EQ(m.settle(), 1);
  EXPECT_TRUE(m.settled());
  EXPECT_EQ(m.relax_stats().solves, 1u);
  ASSERT_GT(relax_to_convergence(passes, 100000), 0);
  EXPECT_LE(max_difference(m, passes), kFixedPointTolerance);
  // Settled: nothing to do, and a node placed by its own link's odometry fits.
  EXPECT_EQ(m.settle(), 0);
  const Experience e3 = m.experiences()[3];
  m.add_experience({e3.x + 2 * std::cos(e3.th + 0.1), e3.y + 2 * std::sin(e3.th + 0.1), wrap(e3.th + 0.2), 0, 0});
  m.add_link({3, 4, 2, 0.1, 0.2, 1});
  EXPECT_EQ(m.settle(), 0);
  EXPECT_EQ(m.relax_stats().solves, 1u);
  // A loop closure 1 m off: solved again, and equal to the passes run to convergence.
  m.add_link({4, 1, 5, 0, 0, 1});
  passes = m;
  EXPECT_EQ(m.settle(), 1);
  EXPECT_EQ(m.relax_stats().solves, 2u);
  EXPECT_EQ(m.relax_stats().fallbacks, 0u);
  ASSERT_GT(relax_to_convergence(passes, 100000), 0);
  EXPECT_LE(max_difference(m, passes), kFixedPointTolerance);
  // exp_loops = 0 turns relaxation off in the default behaviour too.
  ExperienceMapParams off = p;
  off.loops = 0;
  ExperienceMap q(off, Behaviour{});
  q.add_experience({0, 0, 0, 0, 0});
  q.add_experience({1.5, 0, 0, 0, 0});
  q.add_link({0, 1, 1.0, 0, 0, 1});
  EXPECT_EQ(q.settle(), 0);
  EXPECT_EQ(q.experiences()[1].x, 1.5);
}

TEST(RatslamRelaxation, FullCorrectionFallsBackToThePasses) {
  // c = 1 overshoots: on an inconsistent loop the passes have no fixed point, so there is none to
  // solve for; settle() runs the exp_loops passes instead and says so in its statistics.
  ExperienceMap m = random_map(4, 20, 2, 0, 1.0);
  const std::vector<Experience> before = m.experiences();
  EXPECT_FALSE(m.relax_to_fixed_point());
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(m.experiences()[i].x, before[i].x);
  ExperienceMap passes = m;
  m.settle();
  EXPECT_EQ(m.relax_stats().fallbacks, 1u);
  EXPECT_EQ(m.relax_stats().fallback_passes, 100u);
  passes.relax();  // the same 100 passes: the same bits
  EXPECT_EQ(max_difference(m, passes), 0.0);
}

TEST(RatslamRelaxation, DefaultProcessUsesTheDirectSolveCompatThePasses) {
  // A closure through process(): the default map is the converged passes' map, compat's is
  // exactly exp_loops passes.
  for (int compat = 0; compat < 2; ++compat) {
    ExperienceMapParams p;
    p.loops = 100;
    ExperienceMap m(p, Behaviour{compat == 1});
    ExperienceMap ref(p, Behaviour{compat == 1});
    Accumulated step{2.0, 0.0, 0.0, 1.0};
    for (int i = 0; i < 6; ++i) {
      const ActionResult a{Action::CreateNode, 0, 0, std::uint32_t(i), 0};
      m.process(a, step, i);
      ref.apply(a, step, i);
      if (compat) ref.relax();  // compat relaxes on every action frame
    }
    // Back to node 0 with 0.4 m of disagreement.
    const ActionResult closure{Action::CreateEdge, 5, 0, 0, 0};
    const Accumulated back{-9.6, 0.3, kPi, 1.0};
    m.process(closure, back, 7);
    ref.apply(closure, back, 7);
    if (compat) {
      ref.relax();
    } else {
      ASSERT_GT(relax_to_convergence(ref, 200000), 0);
    }
    EXPECT_LE(max_difference(m, ref), compat ? 0.0 : kFixedPointTolerance);
  }
}

}  // namespace
}  // namespace adequa::ratslam
