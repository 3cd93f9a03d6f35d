#pragma once
// Descriptive statistics of a sample, the figures every table of the project reports.
#include <cstddef>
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

}  // namespace adequa
