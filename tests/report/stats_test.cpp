// The statistics every comparison of the report prints (issue 17): Student's t confidence
// interval of a mean and Welch's t test. Reference values from scipy.stats 1.10 (ttest_ind with
// equal_var=False; t.ppf) on the samples of Welch's own 1947 style example.
#include <cmath>

#include <gtest/gtest.h>

#include "harness/util/stats.hpp"

namespace adequa {
namespace {

const std::vector<double> kA = {27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4};
const std::vector<double> kB = {27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4};

TEST(Stats, MeanConfidenceIntervalIsStudents) {
  MeanCi c = mean_ci(kA);
  EXPECT_EQ(c.n, 15u);
  EXPECT_NEAR(c.mean, 20.82, 1e-12);
  EXPECT_NEAR(c.half_width, 1.5532983475481221, 1e-9);
  EXPECT_TRUE(std::isnan(mean_ci({3.0}).half_width));
  EXPECT_NEAR(mean_ci({1.0, 1.0, 1.0}).half_width, 0.0, 0.0);
}

TEST(Stats, WelchTestMatchesTheReference) {
  WelchTest w = welch_t_test(kA, kB);
  EXPECT_NEAR(w.t, -2.455356398286006, 1e-9);
  EXPECT_NEAR(w.p, 0.021378001462866985, 1e-9);
  EXPECT_EQ(compare_times(w), "faster");                 // a's times are lower
  EXPECT_EQ(compare_times(welch_t_test(kB, kA)), "slower");
  EXPECT_EQ(compare_times(w, 0.01), "no significant difference");
}

TEST(Stats, WelchTestEdgeCases) {
  EXPECT_EQ(compare_times(welch_t_test({1.0}, kB)), "too few runs to test");
  EXPECT_EQ(welch_t_test({2.0, 2.0}, {2.0, 2.0}).p, 1.0);
  EXPECT_EQ(welch_t_test({1.0, 1.0}, {2.0, 2.0}).p, 0.0);
  // Identical samples: t = 0, p = 1.
  WelchTest same = welch_t_test(kA, kA);
  EXPECT_NEAR(same.t, 0.0, 1e-12);
  EXPECT_NEAR(same.p, 1.0, 1e-12);
}

}  // namespace
}  // namespace adequa
