// FB2/FB3 oracles: Σ activity = 1 after each step, packet displacement (v sin φ, v cos φ) under path
// integration, rotation, the injection energy curve and its decay, the 10-newest and truncation
// quirks against the fixed behaviour, the action rule, and cpu_pool against cpu.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <numeric>
#include <vector>

#include "algorithms/ratslam/pose_cells.hpp"
#include "harness/units/thread_pool.hpp"

namespace adequa::ratslam {
namespace {
constexpr double kPi = std::numbers::pi;

PoseCellParams nc() {
  PoseCellParams p;
  p.dim_xy = 30;
  p.dim_th = 36;
  p.vt_inject_energy = 0.15;
  return p;
}

double total(const PoseCellNetwork& n) {
  return std::accumulate(n.activity().begin(), n.activity().end(), 0.0);
}

double wrapped_delta(double a, double b, double n) {
  double d = b - a;
  while (d > n / 2) d -= n;
  while (d < -n / 2) d += n;
  return d;
}

TEST(RatslamPoseCells, ActivitySumsToOneAfterEveryStep) {
  PoseCellNetwork net(nc(), Behaviour{});
  for (int s = 0; s < 40; ++s) {
    if (s % 7 == 3) net.inject({true, (s * 5) % 30, (s * 3) % 30, (s * 11) % 36, 0.2});
    net.step(0.3 + 0.01 * s, (s % 5 - 2) * 0.05, nullptr);
    EXPECT_NEAR(total(net), 1.0, 1e-5) << "step " << s;
    for (float v : net.activity()) ASSERT_GE(v, 0.0f);
  }
}

TEST(RatslamPoseCells, PacketMovesBySinCosOfItsHeading) {
  for (int k0 : {0, 4, 9, 13, 18, 27, 31}) {
    PoseCellNetwork net(nc(), Behaviour{});
    std::fill(net.activity().begin(), net.activity().end(), 0.0f);
    net.activity()[net.index(15, 15, k0)] = 1;
    for (int s = 0; s < 5; ++s) net.step(0, 0, nullptr);  // let the packet settle
    const PoseCellCentre c0 = net.centre();
    const double vc = 0.5;
    const int steps = 12;
    for (int s = 0; s < steps; ++s) net.step(vc, 0, nullptr);  // cell size 1 m: v_c = v
    const PoseCellCentre c1 = net.centre();
    const double phi = c0.th * 2 * kPi / 36;
    SCOPED_TRACE("layer " + std::to_string(k0));
    EXPECT_NEAR(wrapped_delta(c0.x, c1.x, 30), steps * vc * std::sin(phi), 0.25);
    EXPECT_NEAR(wrapped_delta(c0.y, c1.y, 30), steps * vc * std::cos(phi), 0.25);
    EXPECT_NEAR(wrapped_delta(c0.th, c1.th, 36), 0, 0.05);
  }
}

TEST(RatslamPoseCells, BackwardsMotionAndRotation) {
  PoseCellNetwork net(nc(), Behaviour{});  // starts at θ layer 18 (φ = π): forwards is −y
  for (int s = 0; s < 5; ++s) net.step(0, 0, nullptr);
  const PoseCellCentre c0 = net.centre();
  for (int s = 0; s < 10; ++s) net.step(-0.4, 0, nullptr);
  EXPECT_NEAR(wrapped_delta(c0.y, net.centre().y, 30), 4.0, 0.25);
  EXPECT_NEAR(wrapped_delta(c0.x, net.centre().x, 30), 0.0, 0.1);
  // ω = 2.5 cells per step for 4 steps: +10 θ cells.
  const PoseCellCentre c1 = net.centre();
  for (int s = 0; s < 4; ++s) net.step(0, 2.5 * 2 * kPi / 36, nullptr);
  EXPECT_NEAR(wrapped_delta(c1.th, net.centre().th, 36), 10.0, 0.1);
  for (int s = 0; s < 4; ++s) net.step(0, -2.5 * 2 * kPi / 36, nullptr);
  EXPECT_NEAR(wrapped_delta(c1.th, net.centre().th, 36), 0.0, 0.1);
}

TEST(RatslamPoseCells, FastMotionSubStepsUnlessCompat) {
  // 1.5 cells per step: the reference's single bilinear step under-counts (§3.4.5, measured
  // 1.34); the fixed behaviour splits it into sub-steps of at most a cell.
  double moved[2];
  for (int compat = 0; compat < 2; ++compat) {
    PoseCellNetwork net(nc(), Behaviour{compat == 1});
    for (int s = 0; s < 5; ++s) net.step(0, 0, nullptr);
    const PoseCellCentre c0 = net.centre();
    for (int s = 0; s < 4; ++s) net.step(1.5, 0, nullptr);
    moved[compat] = -wrapped_delta(c0.y, net.centre().y, 30) / 4;
  }
  EXPECT_NEAR(moved[0], 1.5, 0.1);
  EXPECT_LT(moved[1], 1.45);
}

// §8.7 (FB3 step 5): the reference's wrap drops the two one-axis moves into the corner cell of the
// rotated layer. Activity placed on the two cells that move into that corner across one edge:
// the fixed behaviour keeps every bit of it, compat loses exactly w10 × one + w01 × the other, and
// every other cell is the same in both.
TEST(RatslamPoseCells, CompatLosesTheTwoCornerTermsOfTheWrap) {
  const PoseCellParams p = nc();
  const int N = p.dim_xy;
  const double v = 0.6;
  for (int k : {4, 13, 22, 31}) {  // 40°, 130°, 220°, 310°: one layer per quarter turn q
    SCOPED_TRACE("layer " + std::to_string(k));
    const double phi = k * 2 * kPi / 36;
    const int q = int(std::floor(2 * phi / kPi)) & 3;
    ASSERT_EQ(q, (k * 10) / 90);
    // The motion's sign along i and j in this quadrant (di, dj = v·(sin φ, cos φ)).
    const int si = std::sin(phi) > 0 ? 1 : -1, sj = std::cos(phi) > 0 ? 1 : -1;
    const int ci = si > 0 ? 0 : N - 1, cj = sj > 0 ? 0 : N - 1;  // the corner the motion wraps into
    EXPECT_EQ(leak_corner(q, N), cj * N + ci);
    const int ai = si > 0 ? N - 1 : 0;  // moves along i across the edge into the corner
    const int aj = sj > 0 ? N - 1 : 0;  // moves along j across the edge into the corner
    std::vector<float> out[2];
    double sums[2];
    for (int compat = 0; compat < 2; ++compat) {
      PoseCellNetwork net(p, Behaviour{compat == 1});
      std::fill(net.activity().begin(), net.activity().end(), 0.0f);
      net.activity()[net.index(ai, cj, k)] = 0.5f;
      net.activity()[net.index(ci, aj, k)] = 0.5f;
      net.translate(v, nullptr);
      out[compat] = net.activity();
      sums[compat] = total(net);
    }
    const double wa = std::fabs(v * std::sin(phi)), wb = std::fabs(v * std::cos(phi));
    const double w10 = wa * (1 - wb), w01 = (1 - wa) * wb;
    EXPECT_NEAR(sums[0], 1.0, 1e-6);
    EXPECT_NEAR(sums[0] - sums[1], 0.5 * w10 + 0.5 * w01, 1e-6);
    EXPECT_GT(sums[0] - sums[1], 0.1);  // not negligible: the whole one-axis share of two cells
    PoseCellNetwork probe(p, Behaviour{});
    int differ = 0;
    for (std::size_t c = 0; c < out[0].size(); ++c)
      if (out[0][c] != out[1][c]) {
        ++differ;
        EXPECT_EQ(c, probe.index(ci, cj, k));
      }
    EXPECT_EQ(differ, 1);
  }
}

TEST(RatslamPoseCells, PoolGivesIdenticalActivity) {
  PoseCellNetwork a(nc(), Behaviour{}), b(nc(), Behaviour{});
  ThreadPool pool(3);
  for (int s = 0; s < 30; ++s) {
    if (s % 6 == 2) {
      Injection in{true, (s * 7) % 30, (s * 2) % 30, (s * 5) % 36, 0.15};
      a.inject(in);
      b.inject(in);
    }
    a.step(0.35, 0.07 * ((s % 3) - 1), nullptr);
    b.step(0.35, 0.07 * ((s % 3) - 1), &pool);
    ASSERT_EQ(a.activity(), b.activity()) << "step " << s;
    ASSERT_EQ(a.centre().x, b.centre().x);
    ASSERT_EQ(a.centre().th, b.centre().th);
  }
}

TEST(RatslamPoseCells, KernelsAreNormalisedGaussians) {
  PoseCellNetwork net(nc(), Behaviour{});
  const auto& w = net.kernel_e();
  ASSERT_EQ(w.size(), 7u);
  EXPECT_NEAR(std::accumulate(w.begin(), w.end(), 0.0), 1.0, 1e-6);
  EXPECT_NEAR(w[4] / w[3], std::exp(-0.5), 1e-6);  // σ_E = 1
  const auto& wi = net.kernel_i();
  EXPECT_NEAR(wi[3] / wi[2], std::exp(-1.0 / 8), 1e-6);  // σ_I = 2
}

// ---------------------------------------------------------------------------------------------

ViewCells with_templates(int n, Behaviour b, PoseCellParams p = nc()) {
  ViewCells vc(p, b);
  for (int i = 0; i < n; ++i) vc.on_view_template(std::uint32_t(i), 0, {double(i), 2.0, 3.0});
  return vc;
}

TEST(RatslamViewCells, InjectionEnergyCurve) {
  ViewCells vc(nc(), Behaviour{});
  for (double d : {1.0, 1.5, 2.0, 2.5, 2.8}) EXPECT_NEAR(vc.energy(d), 0.15 * (30 - std::exp(1.2 * d)) / 30, 1e-15);
  EXPECT_GT(vc.energy(std::log(30) / 1.2 - 1e-9), 0);
  EXPECT_LT(vc.energy(std::log(30) / 1.2 + 1e-9), 0);
  EXPECT_NEAR(vc.energy(1.0) / 0.15, 0.889, 1e-3);  // ≈ 0.89·E_max at decay 1 (§3.3)
  // A template seen over consecutive frames injects for two frames, then rests.
  ViewCells cells = with_templates(12, Behaviour{});
  std::vector<double> e;
  for (int f = 0; f < 4; ++f) {
    auto r = cells.on_view_template(0, 0, {});
    e.push_back(r.injection.inject ? r.injection.energy : 0);
  }
  EXPECT_NEAR(e[0], vc.energy(1.0), 1e-15);
  EXPECT_NEAR(e[1], vc.energy(2.0), 1e-15);
  EXPECT_EQ(e[2], 0);
  EXPECT_EQ(e[3], 0);
  EXPECT_NEAR(cells.decay(0), 3.9 - 0.05, 1e-12);  // 1 → 2 (−0.05) → 2.95 (−0.05) → 3.9 − 0.05
  // Resting restores the decay towards A by pc_vt_restore per frame.
  for (int f = 0; f < 100; ++f) cells.on_view_template(5, 0, {});
  EXPECT_EQ(cells.decay(0), 1.0);
}

TEST(RatslamViewCells, TenNewestRuleAndUnsignedWrap) {
  // With 5 templates the fixed rule injects nothing; the reference's unsigned N_vt − 10 wraps and
  // lets every template inject.
  ViewCells fixed = with_templates(5, Behaviour{});
  EXPECT_FALSE(fixed.on_view_template(1, 0, {}).injection.inject);
  ViewCells compat = with_templates(5, Behaviour{true});
  EXPECT_TRUE(compat.on_view_template(1, 0, {}).injection.inject);
  // With 12, templates 0 and 1 inject, 2 does not.
  ViewCells twelve = with_templates(12, Behaviour{});
  EXPECT_TRUE(twelve.on_view_template(1, 0, {}).injection.inject);
  EXPECT_FALSE(twelve.on_view_template(2, 0, {}).injection.inject);
}

TEST(RatslamViewCells, InjectionTruncatesOrRounds) {
  for (int compat = 0; compat < 2; ++compat) {
    ViewCells vc(nc(), Behaviour{compat == 1});
    vc.on_view_template(0, 0, {3.7, 29.6, 5.9});
    for (int i = 1; i < 12; ++i) vc.on_view_template(std::uint32_t(i), 0, {});
    // rel = +2 θ cells.
    auto r = vc.on_view_template(0, 2 * 2 * kPi / 36, {});
    ASSERT_TRUE(r.injection.inject);
    if (compat) {
      EXPECT_EQ(r.injection.x, 3);
      EXPECT_EQ(r.injection.y, 29);
      EXPECT_EQ(r.injection.th, 7);
    } else {
      EXPECT_EQ(r.injection.x, 4);
      EXPECT_EQ(r.injection.y, 0);  // 29.6 rounds to 30, which wraps to 0
      EXPECT_EQ(r.injection.th, 8);
    }
    EXPECT_NEAR(r.vt_delta_pc_th, 2.0, 1e-12);
    // Next frame: a match with rel = 1 cell that does not inject (template 5 is among the 10
    // newest). The reference keeps the stale rotation of the last injection; the fixed behaviour
    // uses this frame's.
    auto s = vc.on_view_template(5, 2 * kPi / 36, {});
    EXPECT_FALSE(s.injection.inject);
    EXPECT_NEAR(s.vt_delta_pc_th, compat ? 2.0 : 1.0, 1e-12);
  }
}

TEST(RatslamExperienceDecider, ActionRules) {
  ExperienceDecider d(nc(), Behaviour{});
  EXPECT_EQ(d.decide({1, 1, 1}, 0, 0, 0, 0).action, Action::None);  // no view templates yet
  ActionResult a = d.decide({1, 1, 1}, 0, 0, 1, 0);
  EXPECT_EQ(a.action, Action::CreateNode);
  EXPECT_EQ(a.dst, 0u);
  EXPECT_EQ(d.decide({1.5, 1, 1}, 0, 0, 1, 0).action, Action::None);  // same template, near
  a = d.decide({4, 1, 1}, 1, 0, 2, 0);                                 // a new template
  EXPECT_EQ(a.action, Action::CreateNode);
  EXPECT_EQ(a.src, 0u);
  EXPECT_EQ(a.dst, 1u);
  // Back on template 0 near experience 0: an edge to it (a loop closure).
  a = d.decide({1.2, 1.1, 1}, 0, 1, 2, 0);
  EXPECT_EQ(a.action, Action::CreateEdge);
  EXPECT_EQ(a.src, 1u);
  EXPECT_EQ(a.dst, 0u);
  // Template 0 again but far from experience 0 in pose-cell space: a new experience.
  a = d.decide({10, 10, 1}, 0, 0, 2, 0);
  EXPECT_EQ(a.action, Action::CreateNode);
  EXPECT_EQ(a.dst, 2u);
  // The distance wraps in each axis and subtracts the heading correction.
  EXPECT_NEAR(d.distance({29.5, 1, 1}, 0, 0), std::hypot(1.5, 0.0), 1e-12);
  EXPECT_NEAR(d.distance({1, 1, 3}, 0, 2), 0, 1e-12);
}

}  // namespace
}  // namespace adequa::ratslam
