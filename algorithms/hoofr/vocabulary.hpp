#pragma once
// Binary bag of words for place recognition (hoofr.md §3.6, after Gálvez-López and Tardós 2012):
// a hierarchical k-majority tree over 256-bit descriptors (k-means with Hamming distance and
// bitwise-majority centres), tf-idf weights, L1 scoring and an inverted-index database.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "algorithms/hoofr/features.hpp"

namespace adequa::hoofr {

// Sparse, L1-normalised bag-of-words vector: (word, weight) sorted by word.
using BowVector = std::vector<std::pair<std::uint32_t, float>>;

// s(v1, v2) = 1 - 0.5 * |v1 - v2|_1 for L1-normalised vectors (hoofr.md §3.6), in [0, 1].
double bow_score(const BowVector& a, const BowVector& b);

struct VocabularyOptions {
  int branching = 10;  // k
  int depth = 4;       // L: up to k^L words
  int iterations = 10; // k-majority iterations per node
  std::uint64_t seed = 1;
};

class Vocabulary {
 public:
  // images[i] = the descriptors of training image i (idf counts images).
  static Vocabulary train(const std::vector<std::vector<Descriptor>>& images, const VocabularyOptions& opts);
  // Binary file "ADQVOC1": InputError naming the file when it is missing, truncated or corrupt
  // (its content hash is checked).
  static Vocabulary load(const std::filesystem::path& path);
  void save(const std::filesystem::path& path) const;

  std::size_t words() const { return word_node_.size(); }
  int branching() const { return k_; }
  int depth() const { return depth_; }
  bool empty() const { return nodes_.empty(); }
  // Leaf word of one descriptor (greedy descent, ties to the lower child).
  std::uint32_t word(const Descriptor& d) const;
  // tf-idf vector of a set of descriptors, L1-normalised.
  BowVector transform(const std::vector<Descriptor>& descs) const;
  float idf(std::uint32_t word) const { return weight_[word]; }

 private:
  struct Node {
    Descriptor centre;
    std::uint32_t first_child = 0;  // index of the first child; children are contiguous
    std::uint32_t children = 0;     // 0 for a leaf
    std::int32_t word = -1;
  };
  int k_ = 10, depth_ = 4;
  std::vector<Node> nodes_;            // node 0 is the root
  std::vector<std::uint32_t> word_node_;
  std::vector<float> weight_;          // idf per word
};

// Inverted index over keyframes' BoW vectors.
class BowDatabase {
 public:
  void add(int id, const BowVector& v);
  // Scores of every stored entry sharing a word with v, by id.
  std::map<int, double> query(const BowVector& v) const;
  const BowVector* get(int id) const;
  std::size_t size() const { return vectors_.size(); }

 private:
  std::map<std::uint32_t, std::vector<std::pair<int, float>>> index_;
  std::map<int, BowVector> vectors_;
};

// The shipped vocabulary (source_dir()/algorithms/hoofr/data/hoofr_vocabulary.bin).
std::filesystem::path default_vocabulary_path();

}  // namespace adequa::hoofr
