// FB1 oracles: patch normalisation on hand-computed views, template matching ties, the panoramic
// shift, the non-panoramic window, learning, and the data-parallel search against the scalar one.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "algorithms/ratslam/local_view.hpp"
#include "harness/units/thread_pool.hpp"

namespace adequa::ratslam {
namespace {

LocalViewParams small(int X, int Y, bool panoramic) {
  LocalViewParams p;
  p.template_x = X;
  p.template_y = Y;
  p.panoramic = panoramic;
  p.step_match = 1;
  p.shift_match = 1;
  p.match_threshold = 0.1;
  return p;
}

TEST(RatslamLocalView, PatchNormalisationHandComputed) {
  // A 3x1 view [0, 0.3, 0.6] with radius 1: the clamped neighbourhoods are
  //   x=0: rows clamp, columns {0,0,1} -> values {0,0,0.3} x3 rows: m = 0.1, s = sqrt(0.02) = 0.141421
  //   x=1: {0,0.3,0.6}: m = 0.3, s = sqrt(0.06) = 0.244949
  //   x=2: {0.3,0.6,0.6}: m = 0.5, s = sqrt(0.02)
  // V' = clamp01(((v − m)/s + 3)/6).
  LocalViewParams p = small(3, 1, false);
  p.patch_normalise = 1;
  LocalView lv(p, Behaviour{});
  std::vector<double> v = {0.0, 0.3, 0.6};
  lv.patch_normalise(v);
  const double s02 = std::sqrt(0.02);
  EXPECT_NEAR(v[0], ((0.0 - 0.1) / s02 + 3) / 6, 1e-12);  // 0.382149
  EXPECT_NEAR(v[1], 0.5, 1e-12);
  EXPECT_NEAR(v[2], ((0.6 - 0.5) / s02 + 3) / 6, 1e-12);  // 0.617851
  // A flat view: std 0. The reference maps it to 1.0 (NaN through its clamp), fixed to 0.5.
  // (0.5 sums exactly, so the deviation is exactly 0.)
  std::vector<double> flat = {0.5, 0.5, 0.5};
  LocalView(p, Behaviour{true}).patch_normalise(flat);
  EXPECT_EQ(flat[0], 1.0);
  // 0.4 does not sum exactly: the deviation is rounding noise (~1e-17), which the reference
  // amplifies into an arbitrary z-score; the fixed behaviour treats it as flat.
  flat = {0.4, 0.4, 0.4};
  lv.patch_normalise(flat);
  EXPECT_EQ(flat[0], 0.5);
  EXPECT_EQ(flat[1], 0.5);
  // Below the minimum deviation: 0.5; a big z-score clamps to 1.
  p.min_patch_std = 0.5;
  std::vector<double> w = {0.0, 0.3, 0.6};
  LocalView(p, Behaviour{}).patch_normalise(w);
  EXPECT_EQ(w[0], 0.5);
  p.min_patch_std = 0;
  p.template_x = 5;
  std::vector<double> spike = {0, 0, 1, 0, 0};  // x=2: {0,1,0}: m=1/3, s=0.4714: z = 1.414 -> 0.7357
  LocalView(p, Behaviour{}).patch_normalise(spike);
  EXPECT_NEAR(spike[2], ((1 - 1.0 / 3) / std::sqrt(2.0 / 9) + 3) / 6, 1e-12);
}

TEST(RatslamLocalView, PreprocessBlockMeansAndCrop) {
  LocalViewParams p = small(2, 1, false);
  p.crop_x_min = 1;  // 5 wide image, crop [1, 5): two blocks of 2 columns, rows [0, 2)
  p.shift_match = 0;
  LocalView lv(p, Behaviour{});
  const std::uint8_t img[] = {255, 0, 51, 102, 153,   //
                              255, 0, 51, 102, 153};
  float view[2];
  const double mu = lv.preprocess(img, 5, 2, 5, view);
  EXPECT_FLOAT_EQ(view[0], float((0 + 51) / 2.0 / 255));
  EXPECT_FLOAT_EQ(view[1], float((102 + 153) / 2.0 / 255));
  EXPECT_NEAR(mu, (view[0] + view[1]) / 2, 1e-7);
}

TEST(RatslamLocalView, TiesKeepLowerIdAndSmallerOffset) {
  LocalViewParams p = small(4, 1, true);
  LocalView lv(p, Behaviour{});
  const float t[] = {0.5f, 0.5f, 0.5f, 0.5f};
  lv.store().add(t, 0.5f);  // id 0
  lv.store().add(t, 0.5f);  // id 1, identical
  const float v[] = {0.5f, 0.5f, 0.5f, 0.75f};
  // Every template and every offset gives the same sum 0.25: the first (id 0, offset 0) wins.
  TemplateMatch m = lv.compare(v, 0.5625, nullptr);
  EXPECT_EQ(m.id, 0);
  EXPECT_EQ(m.offset, 0);
  EXPECT_NEAR(m.error, 0.25 / 4, 1e-7);
  ThreadPool pool(2);
  TemplateMatch mp = lv.compare(v, 0.5625, &pool);
  EXPECT_EQ(mp.id, 0);
  EXPECT_EQ(mp.offset, 0);
  // A strictly better later template replaces the best.
  const float u[] = {0.5f, 0.5f, 0.5f, 0.7f};
  lv.store().add(u, 0.55f);
  EXPECT_EQ(lv.compare(v, 0.5625, nullptr).id, 2);
  EXPECT_EQ(lv.compare(v, 0.5625, &pool).id, 2);
}

TEST(RatslamLocalView, PanoramicShiftGivesHeading) {
  LocalViewParams p = small(12, 2, true);
  p.step_match = 1;
  std::vector<float> t(24);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 12; ++x) t[y * 12 + x] = float(0.1 + 0.07 * ((x * 5 + y) % 12));
  const double pi = std::numbers::pi;
  for (bool compat : {false, true}) {
    SCOPED_TRACE(compat ? "compat" : "fixed");
    LocalView lv(p, Behaviour{compat});
    lv.store().add(t.data(), 0.5f);
    // V(x) = T((x + 3) mod X): the current panorama is the stored one shifted by +3 columns.
    // The reference reads that as a turn by +2π·3/12 (columns counter-clockwise); the fixed
    // behaviour by −2π·3/12 (columns clockwise, as rendered panoramas: see test_rendered.cpp).
    const double sign = compat ? 1 : -1;
    std::vector<float> v(24);
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 12; ++x) v[y * 12 + x] = t[y * 12 + (x + 3) % 12];
    TemplateMatch m = lv.compare(v.data(), 0.5, nullptr);
    EXPECT_EQ(m.offset, 3);
    EXPECT_EQ(m.error, 0);
    EXPECT_NEAR(m.rel_rad, sign * 2 * pi * 3 / 12, 1e-12);
    // Shift by 9 = −3: rel wraps to ∓π/2.
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 12; ++x) v[y * 12 + x] = t[y * 12 + (x + 9) % 12];
    m = lv.compare(v.data(), 0.5, nullptr);
    EXPECT_EQ(m.offset, 9);
    EXPECT_NEAR(m.rel_rad, -sign * pi / 2, 1e-12);
    // Half a turn is +π either way (the range is (−π, π]).
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 12; ++x) v[y * 12 + x] = t[y * 12 + (x + 6) % 12];
    m = lv.compare(v.data(), 0.5, nullptr);
    EXPECT_EQ(m.offset, 6);
    EXPECT_NEAR(m.rel_rad, pi, 1e-12);
  }
}

TEST(RatslamLocalView, NonPanoramicComparesCentralWindow) {
  LocalViewParams p = small(10, 1, false);
  p.shift_match = 2;
  LocalView lv(p, Behaviour{});
  std::vector<float> t(10);
  for (int x = 0; x < 10; ++x) t[x] = float(x) / 10;
  lv.store().add(t.data(), 0.45f);
  // V'(S + x) = T(o + x) with o = 3 for the 6 central columns.
  std::vector<float> v(10, 0.9f);
  for (int x = 0; x < 6; ++x) v[2 + x] = t[3 + x];
  TemplateMatch m = lv.compare(v.data(), 0.45, nullptr);
  EXPECT_EQ(m.offset, 3);
  EXPECT_EQ(m.error, 0);
  EXPECT_EQ(m.rel_rad, 0);
}

TEST(RatslamLocalView, LearnsWhenNothingMatches) {
  LocalViewParams p = small(4, 1, true);
  p.match_threshold = 0.05;
  LocalView lv(p, Behaviour{});
  const float a[] = {0.1f, 0.9f, 0.1f, 0.9f};
  ViewResult r = lv.process(a, 0.5, nullptr);
  EXPECT_TRUE(r.learnt);
  EXPECT_EQ(r.vt, 0u);
  r = lv.process(a, 0.5, nullptr);
  EXPECT_FALSE(r.learnt);
  EXPECT_EQ(r.vt, 0u);
  const float b[] = {0.9f, 0.9f, 0.9f, 0.1f};
  r = lv.process(b, 0.7, nullptr);
  EXPECT_TRUE(r.learnt);
  EXPECT_EQ(r.vt, 1u);
  EXPECT_EQ(lv.store().size(), 2u);
}

TEST(RatslamLocalView, PoolMatchesScalarOnRandomTemplates) {
  for (bool panoramic : {true, false}) {
    LocalViewParams p = small(60, 10, panoramic);
    p.step_match = panoramic ? 5 : 1;
    p.shift_match = 5;
    p.match_threshold = 1;
    LocalView lv(p, Behaviour{});
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0, 1);
    std::vector<float> t(600);
    for (int n = 0; n < 500; ++n) {
      for (float& x : t) x = u(rng);
      lv.store().add(t.data(), 0.5f);
    }
    ThreadPool pool(3);
    for (int q = 0; q < 20; ++q) {
      for (float& x : t) x = u(rng);
      TemplateMatch a = lv.compare(t.data(), 0.5, nullptr), b = lv.compare(t.data(), 0.5, &pool);
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.offset, b.offset);
      EXPECT_EQ(a.error, b.error);
    }
  }
}

// Exhaustive search (every template, every offset, no bound, no early exit) with the same row
// order: the branch-and-bound with its row-sum lower bound must give the same answer.
TEST(RatslamLocalView, BoundedSearchEqualsExhaustive) {
  LocalViewParams p = small(60, 10, true);
  p.step_match = 5;
  p.match_threshold = 1;
  LocalView lv(p, Behaviour{});
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0.3f, 0.7f);
  std::vector<float> t(600);
  for (int n = 0; n < 300; ++n) {
    for (float& x : t) x = u(rng);
    lv.store().add(t.data(), 0.5f);
  }
  std::normal_distribution<float> g(0, 0.03f);
  for (int q = 0; q < 30; ++q) {
    std::vector<float> v(600);
    const float* base = lv.store().data(std::size_t(q * 9));
    for (int i = 0; i < 600; ++i) v[i] = q % 3 == 0 ? u(rng) : base[(i / 60) * 60 + (i % 60 + 5 * (q % 12)) % 60] + g(rng);
    std::vector<float> vdup(1200);
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 120; ++x) vdup[y * 120 + x] = v[y * 60 + x % 60];
    float best = std::numeric_limits<float>::infinity();
    std::int64_t id = -1;
    int off = 0;
    for (std::size_t n = 0; n < lv.store().size(); ++n)
      for (int o = 0; o < 60; o += 5) {
        float sum = 0;
        for (int y = 0; y < 10; ++y) sum += sad(vdup.data() + y * 120 + 60 - o, lv.store().data(n) + y * 60, 60);
        if (sum < best) {
          best = sum;
          id = std::int64_t(n);
          off = o;
        }
      }
    TemplateMatch m = lv.compare(v.data(), 0.5, nullptr);
    EXPECT_EQ(m.id, id) << q;
    EXPECT_EQ(m.offset, off) << q;
    EXPECT_EQ(m.error, double(best) / 600) << q;
  }
}

TEST(RatslamLocalView, SadIsExactOnSmallIntegers) {
  std::vector<float> a(61), b(61);
  double expect = 0;
  for (int i = 0; i < 61; ++i) {
    a[i] = float(i % 7);
    b[i] = float((i * 3) % 5);
    expect += std::fabs(a[i] - b[i]);
  }
  EXPECT_EQ(sad(a.data(), b.data(), 61), float(expect));
  EXPECT_EQ(sad(a.data(), b.data(), 3), float(std::fabs(0 - 0) + std::fabs(1 - 3) + std::fabs(2 - 1)));
}

}  // namespace
}  // namespace adequa::ratslam
