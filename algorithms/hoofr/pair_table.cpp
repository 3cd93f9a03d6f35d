#include "algorithms/hoofr/pair_table.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

#include "algorithms/hoofr/pattern.hpp"
#include "harness/util/error.hpp"
#include "harness/util/plot.hpp"

namespace adequa::hoofr {

std::vector<int> random_pairs(std::uint64_t seed) {
  std::vector<int> idx(kCandidatePairs);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 gen(seed);
  for (std::size_t i = idx.size() - 1; i > 0; --i) std::swap(idx[i], idx[std::size_t(gen() % (i + 1))]);
  idx.resize(kPairs);
  return idx;
}

void TestMatrix::reset(std::size_t n) {
  rows = n;
  words_per_column = (n + 63) / 64;
  words.assign(words_per_column * kCandidatePairs, 0);
}

std::size_t TestMatrix::count(int c) const {
  std::size_t n = 0;
  const std::uint64_t* w = &words[std::size_t(c) * words_per_column];
  for (std::size_t i = 0; i < words_per_column; ++i) n += std::size_t(__builtin_popcountll(w[i]));
  return n;
}

std::size_t TestMatrix::count_both(int c1, int c2) const {
  std::size_t n = 0;
  const std::uint64_t* a = &words[std::size_t(c1) * words_per_column];
  const std::uint64_t* b = &words[std::size_t(c2) * words_per_column];
  for (std::size_t i = 0; i < words_per_column; ++i) n += std::size_t(__builtin_popcountll(a[i] & b[i]));
  return n;
}

namespace {
double correlation(const TestMatrix& m, const std::vector<double>& mu, int a, int b) {
  // Pearson correlation of two binary columns (hoofr.md §2.6.3 step 4).
  const double pab = double(m.count_both(a, b)) / double(m.rows);
  const double den = std::sqrt(mu[std::size_t(a)] * (1 - mu[std::size_t(a)]) * mu[std::size_t(b)] * (1 - mu[std::size_t(b)]));
  return den > 0 ? std::abs(pab - mu[std::size_t(a)] * mu[std::size_t(b)]) / den : 1.0;
}
std::vector<double> column_means(const TestMatrix& m) {
  std::vector<double> mu(kCandidatePairs);
  for (int c = 0; c < kCandidatePairs; ++c) mu[std::size_t(c)] = m.rows ? double(m.count(c)) / double(m.rows) : 0.0;
  return mu;
}
}  // namespace

PairLearning pair_statistics(const TestMatrix& m, const std::vector<int>& pairs) {
  PairLearning out;
  out.pairs = pairs;
  out.keypoints = m.rows;
  const std::vector<double> mu = column_means(m);
  for (int p : pairs) out.mean_imbalance += std::abs(mu[std::size_t(p)] - 0.5);
  out.mean_imbalance /= double(std::max<std::size_t>(1, pairs.size()));
  for (std::size_t i = 0; i < pairs.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) out.max_correlation = std::max(out.max_correlation, correlation(m, mu, pairs[i], pairs[j]));
  return out;
}

PairLearning learn_pairs(const TestMatrix& m, double t) {
  const std::vector<double> mu = column_means(m);
  std::vector<int> order;
  for (int c = 0; c < kCandidatePairs; ++c)
    if (mu[std::size_t(c)] > 0 && mu[std::size_t(c)] < 1) order.push_back(c);
  if (order.size() < std::size_t(kPairs))
    throw InputError("pair learning", std::to_string(order.size()) + " non-constant tests over " + std::to_string(m.rows) + " keypoints",
                     "at least 256 (use more, and more varied, training images)");
  // Most balanced first; ties by ascending pair index (stable sort keeps index order).
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return std::abs(mu[std::size_t(a)] - 0.5) < std::abs(mu[std::size_t(b)] - 0.5); });
  for (;; t += 0.05) {
    std::vector<int> accepted{order[0]};
    for (std::size_t i = 1; i < order.size() && accepted.size() < std::size_t(kPairs); ++i) {
      bool ok = true;
      for (int a : accepted)
        if (correlation(m, mu, order[i], a) >= t) {
          ok = false;
          break;
        }
      if (ok) accepted.push_back(order[i]);
    }
    if (accepted.size() == std::size_t(kPairs)) {
      PairLearning out = pair_statistics(m, accepted);
      out.threshold = t;
      return out;
    }
  }
}

std::vector<int> load_pairs(const std::filesystem::path& path) {
  const json j = load_json_file(path);
  JsonView v(j, path.string());
  v.require_format("adequa.hoofr_pairs/1");
  JsonView arr = v.at("pairs");
  arr.require_array();
  if (arr.size() != std::size_t(kPairs)) arr.fail("an array of exactly 256 pair indices");
  std::vector<int> out;
  std::set<int> seen;
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const long long p = arr.at(i).get_int();
    if (p < 0 || p >= kCandidatePairs) arr.at(i).fail("a pair index in [0, 1175]");
    if (!seen.insert(int(p)).second) arr.at(i).fail("distinct pair indices");
    out.push_back(int(p));
  }
  return out;
}

std::filesystem::path default_pairs_path() { return source_dir() / "algorithms/hoofr/data/hoofr_pairs.json"; }

const std::vector<int>& default_pairs() {
  static const std::vector<int> p = load_pairs(default_pairs_path());
  return p;
}

}  // namespace adequa::hoofr
