#pragma once
// The descriptor's 256 tests among the 1176 candidate pairs: learnt by the project (hoofr.md
// §2.6.3, greedy selection of balanced, uncorrelated tests) and shipped as
// algorithms/hoofr/data/hoofr_pairs.json, or a seeded random table (§2.6.4) as a baseline.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::hoofr {

// §2.6.4: Fisher–Yates shuffle of 0..1175 driven by std::mt19937_64(seed); step i (from the
// top) swaps with index raw % (i + 1) (modulo reduction of the raw 64-bit output, a documented
// rule that is the same with every standard library); the first 256 are kept.
std::vector<int> random_pairs(std::uint64_t seed);

// Test bits of n keypoints for the 1176 candidates, stored column-wise packed: column c is
// words[c * words_per_column ...], bit r of the column is keypoint r.
struct TestMatrix {
  std::size_t rows = 0, words_per_column = 0;
  std::vector<std::uint64_t> words;
  void reset(std::size_t n);
  void set(std::size_t row, int column) { words[std::size_t(column) * words_per_column + row / 64] |= 1ull << (row % 64); }
  std::size_t count(int column) const;
  std::size_t count_both(int c1, int c2) const;
};

struct PairLearning {
  std::vector<int> pairs;      // in acceptance order
  double threshold = 0;        // final correlation threshold t
  double mean_imbalance = 0;   // mean |mu - 0.5| of the selected tests
  double max_correlation = 0;  // maximum pairwise |rho| of the selected set
  std::size_t keypoints = 0;
};
// §2.6.3 steps 3–5. InputError when fewer than 256 non-constant tests exist.
PairLearning learn_pairs(const TestMatrix& m, double start_threshold = 0.7);
// §2.6.3 step 6 statistics of any table (e.g. the random one) on the same data.
PairLearning pair_statistics(const TestMatrix& m, const std::vector<int>& pairs);

// Reads and checks a table file ("format": "adequa.hoofr_pairs/1"): 256 distinct indices in
// [0, 1175]; InputError naming the file and key otherwise.
std::vector<int> load_pairs(const std::filesystem::path& path);
// The shipped learnt table (source_dir()/algorithms/hoofr/data/hoofr_pairs.json).
std::filesystem::path default_pairs_path();
const std::vector<int>& default_pairs();

}  // namespace adequa::hoofr
