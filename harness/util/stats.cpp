#include "harness/util/stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/math/distributions/students_t.hpp>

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

MeanCi mean_ci(const std::vector<double>& xs, double level) {
  MeanCi c;
  c.level = level;
  const SampleStats st = compute_stats(xs);
  c.n = st.n;
  c.mean = st.mean;
  c.std = st.std;
  if (st.n < 2) {
    c.half_width = std::numeric_limits<double>::quiet_NaN();
    return c;
  }
  const boost::math::students_t dist(double(st.n - 1));
  const double q = boost::math::quantile(boost::math::complement(dist, (1 - level) / 2));
  c.half_width = q * st.std / std::sqrt(double(st.n));
  return c;
}

WelchTest welch_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  WelchTest w;
  const SampleStats sa = compute_stats(a), sb = compute_stats(b);
  w.mean_a = sa.mean;
  w.mean_b = sb.mean;
  w.n_a = sa.n;
  w.n_b = sb.n;
  if (sa.n < 2 || sb.n < 2) {
    w.t = w.df = w.p = std::numeric_limits<double>::quiet_NaN();
    return w;
  }
  const double va = sa.std * sa.std / double(sa.n), vb = sb.std * sb.std / double(sb.n);
  const double se2 = va + vb;
  if (se2 <= 0) {
    w.df = double(sa.n + sb.n - 2);
    w.t = sa.mean == sb.mean ? 0 : std::copysign(std::numeric_limits<double>::infinity(), sa.mean - sb.mean);
    w.p = sa.mean == sb.mean ? 1 : 0;
    return w;
  }
  w.t = (sa.mean - sb.mean) / std::sqrt(se2);
  w.df = se2 * se2 / (va * va / double(sa.n - 1) + vb * vb / double(sb.n - 1));
  const boost::math::students_t dist(w.df);
  w.p = 2 * boost::math::cdf(boost::math::complement(dist, std::abs(w.t)));
  return w;
}

std::string compare_times(const WelchTest& w, double alpha) {
  if (std::isnan(w.p)) return "too few runs to test";
  if (w.p >= alpha) return "no significant difference";
  return w.mean_a < w.mean_b ? "faster" : "slower";
}

}  // namespace adequa
