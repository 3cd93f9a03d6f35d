#include "harness/util/stats.hpp"

#include <algorithm>
#include <cmath>

namespace adequa {

double percentile_sorted(const std::vector<double>& s, double p) {
  if (s.empty()) return 0.0;
  double pos = p / 100.0 * double(s.size() - 1);
  std::size_t lo = std::size_t(std::floor(pos));
  std::size_t hi = std::min(lo + 1, s.size() - 1);
  double f = pos - double(lo);
  return s[lo] + (s[hi] - s[lo]) * f;
}

SampleStats compute_stats(std::vector<double> xs) {
  SampleStats st;
  st.n = xs.size();
  if (xs.empty()) return st;
  std::sort(xs.begin(), xs.end());
  double sum = 0;
  for (double x : xs) sum += x;
  st.mean = sum / double(xs.size());
  double ss = 0;
  for (double x : xs) ss += (x - st.mean) * (x - st.mean);
  st.std = xs.size() > 1 ? std::sqrt(ss / double(xs.size() - 1)) : 0.0;
  st.median = percentile_sorted(xs, 50);
  st.p5 = percentile_sorted(xs, 5);
  st.p95 = percentile_sorted(xs, 95);
  st.min = xs.front();
  st.max = xs.back();
  return st;
}

json to_json(const SampleStats& s) {
  return json{{"n", s.n}, {"mean", s.mean}, {"std", s.std}, {"median", s.median},
              {"p5", s.p5}, {"p95", s.p95}, {"min", s.min}, {"max", s.max}};
}

}  // namespace adequa
