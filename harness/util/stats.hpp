#pragma once
// Descriptive statistics of a sample, the figures every table of the project reports.
#include <cstddef>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa {

struct SampleStats {
  std::size_t n = 0;
  double mean = 0, std = 0, median = 0, p5 = 0, p95 = 0, min = 0, max = 0;
};

// std is the sample standard deviation (n − 1); percentiles by linear interpolation.
SampleStats compute_stats(std::vector<double> xs);
double percentile_sorted(const std::vector<double>& sorted, double p);  // p in [0, 100]
json to_json(const SampleStats& s);

// The mean of a sample with its two-sided confidence interval from Student's t distribution
// (n − 1 degrees of freedom): mean ± half_width. n < 2 has no interval (half_width NaN).
struct MeanCi {
  std::size_t n = 0;
  double mean = 0, std = 0, half_width = 0, level = 0.95;
  double lo() const { return mean - half_width; }
  double hi() const { return mean + half_width; }
};
MeanCi mean_ci(const std::vector<double>& xs, double level = 0.95);

// Welch's unequal-variance t test of two samples' means: t, the Welch–Satterthwaite degrees of
// freedom and the two-sided p value. Each sample needs n >= 2 (else p is NaN). Two samples without
// any spread have p = 0 when their means differ and 1 when they are equal.
struct WelchTest {
  double t = 0, df = 0, p = 0;
  double mean_a = 0, mean_b = 0;
  std::size_t n_a = 0, n_b = 0;
};
WelchTest welch_t_test(const std::vector<double>& a, const std::vector<double>& b);

// The words a report prints for "a against b" (times: lower is faster) at significance alpha:
// "faster", "slower", "no significant difference", or "too few runs to test" (n < 2 on a side).
std::string compare_times(const WelchTest& w, double alpha = 0.05);

}  // namespace adequa
