#include "algorithms/hoofr/vocabulary.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/plot.hpp"

namespace adequa::hoofr {

double bow_score(const BowVector& a, const BowVector& b) {
  // For L1-normalised vectors, |a - b|_1 = 2 - sum over common words of (|x| + |y| - |x - y|).
  double common = 0;
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i].first < b[j].first)
      ++i;
    else if (b[j].first < a[i].first)
      ++j;
    else {
      const double x = a[i].second, y = b[j].second;
      common += std::abs(x) + std::abs(y) - std::abs(x - y);
      ++i;
      ++j;
    }
  }
  return 0.5 * common;
}

namespace {
Descriptor majority(const std::vector<const Descriptor*>& members) {
  // Bitwise majority (ties give 1 when the count is exactly half: a fixed rule).
  std::array<int, 256> ones{};
  for (const Descriptor* d : members)
    for (int k = 0; k < 256; ++k) ones[std::size_t(k)] += d->bit(k);
  Descriptor c;
  for (int k = 0; k < 256; ++k)
    if (2 * ones[std::size_t(k)] >= int(members.size())) c.set_bit(k);
  return c;
}
}  // namespace

Vocabulary Vocabulary::train(const std::vector<std::vector<Descriptor>>& images, const VocabularyOptions& o) {
  Vocabulary v;
  v.k_ = o.branching;
  v.depth_ = o.depth;
  std::vector<const Descriptor*> all;
  for (const auto& im : images)
    for (const Descriptor& d : im) all.push_back(&d);
  if (all.empty()) throw InputError("vocabulary training", "no descriptors", "at least one training image with features");
  std::mt19937_64 rng(o.seed);
  v.nodes_.push_back(Node{});
  // Breadth-first: (node index, members, level).
  struct Work {
    std::uint32_t node;
    std::vector<const Descriptor*> members;
    int level;
  };
  std::vector<Work> queue;
  queue.push_back({0, all, 0});
  for (std::size_t qi = 0; qi < queue.size(); ++qi) {
    Work w = std::move(queue[qi]);
    if (w.level >= v.depth_ || w.members.size() <= 1) continue;
    const std::size_t k = std::min<std::size_t>(std::size_t(v.k_), w.members.size());
    // k-means++ seeding with Hamming distance, from the seeded generator.
    std::vector<Descriptor> centres;
    centres.push_back(*w.members[std::size_t(rng() % w.members.size())]);
    std::vector<double> dist(w.members.size(), 1e18);
    while (centres.size() < k) {
      double total = 0;
      for (std::size_t i = 0; i < w.members.size(); ++i) {
        const double d = hamming(*w.members[i], centres.back());
        dist[i] = std::min(dist[i], d * d);
        total += dist[i];
      }
      if (total <= 0) break;
      double r = double(rng() >> 11) * (1.0 / 9007199254740992.0) * total;
      std::size_t pick = 0;
      for (; pick + 1 < w.members.size(); ++pick) {
        r -= dist[pick];
        if (r <= 0) break;
      }
      centres.push_back(*w.members[pick]);
    }
    std::vector<int> assign(w.members.size(), -1);
    std::vector<std::vector<const Descriptor*>> groups;
    for (int it = 0; it < o.iterations; ++it) {
      bool changed = false;
      for (std::size_t i = 0; i < w.members.size(); ++i) {
        int best = 0, bd = 257;
        for (std::size_t c = 0; c < centres.size(); ++c) {
          const int d = hamming(*w.members[i], centres[c]);
          if (d < bd) {
            bd = d;
            best = int(c);
          }
        }
        if (assign[i] != best) changed = true;
        assign[i] = best;
      }
      groups.assign(centres.size(), {});
      for (std::size_t i = 0; i < w.members.size(); ++i) groups[std::size_t(assign[i])].push_back(w.members[i]);
      if (!changed && it > 0) break;
      for (std::size_t c = 0; c < centres.size(); ++c)
        if (!groups[c].empty()) centres[c] = majority(groups[c]);
    }
    std::erase_if(groups, [](const auto& g) { return g.empty(); });
    if (groups.size() <= 1 && w.level > 0) continue;  // cannot split further: a leaf
    const std::uint32_t first = std::uint32_t(v.nodes_.size());
    v.nodes_[w.node].first_child = first;
    v.nodes_[w.node].children = std::uint32_t(groups.size());
    for (auto& g : groups) {
      Node n;
      n.centre = majority(g);
      v.nodes_.push_back(n);
    }
    for (std::size_t c = 0; c < groups.size(); ++c) queue.push_back({first + std::uint32_t(c), std::move(groups[c]), w.level + 1});
  }
  for (std::uint32_t i = 1; i < v.nodes_.size(); ++i)
    if (v.nodes_[i].children == 0) {
      v.nodes_[i].word = std::int32_t(v.word_node_.size());
      v.word_node_.push_back(i);
    }
  // idf = ln(N / n_i) over training images (hoofr.md §3.6 tf-idf).
  v.weight_.assign(v.word_node_.size(), 0.f);
  std::vector<int> seen(v.word_node_.size(), -1), images_with(v.word_node_.size(), 0);
  for (std::size_t im = 0; im < images.size(); ++im)
    for (const Descriptor& d : images[im]) {
      const std::uint32_t w = v.word(d);
      if (seen[w] != int(im)) {
        seen[w] = int(im);
        ++images_with[w];
      }
    }
  for (std::size_t w = 0; w < v.weight_.size(); ++w)
    v.weight_[w] = images_with[w] ? float(std::log(double(images.size()) / images_with[w])) : 0.f;
  // Words seen in every image would get weight 0 and never count; keep a small positive floor
  // so that a vocabulary trained on few images still scores.
  for (float& w : v.weight_) w = std::max(w, 1e-3f);
  return v;
}

std::uint32_t Vocabulary::word(const Descriptor& d) const {
  std::uint32_t n = 0;
  while (nodes_[n].children) {
    std::uint32_t best = nodes_[n].first_child;
    int bd = 257;
    for (std::uint32_t c = nodes_[n].first_child; c < nodes_[n].first_child + nodes_[n].children; ++c) {
      const int dist = hamming(d, nodes_[c].centre);
      if (dist < bd) {
        bd = dist;
        best = c;
      }
    }
    n = best;
  }
  return nodes_[n].word < 0 ? 0u : std::uint32_t(nodes_[n].word);
}

BowVector Vocabulary::transform(const std::vector<Descriptor>& descs) const {
  std::map<std::uint32_t, double> acc;
  for (const Descriptor& d : descs) {
    const std::uint32_t w = word(d);
    acc[w] += weight_[w];
  }
  double total = 0;
  for (const auto& [w, x] : acc) total += x;
  BowVector out;
  out.reserve(acc.size());
  for (const auto& [w, x] : acc) out.emplace_back(w, float(total > 0 ? x / total : 0));
  return out;
}

// File layout: "ADQVOC1\n", then int32 k, depth, node count, word count; nodes (32-byte centre,
// uint32 first_child, uint32 children, int32 word); float idf per word; then the 16-hex-digit
// content hash of everything before it.
void Vocabulary::save(const std::filesystem::path& path) const {
  std::string s = "ADQVOC1\n";
  auto put = [&](const void* p, std::size_t n) { s.append(static_cast<const char*>(p), n); };
  const std::int32_t hdr[4] = {k_, depth_, std::int32_t(nodes_.size()), std::int32_t(word_node_.size())};
  put(hdr, sizeof hdr);
  for (const Node& n : nodes_) {
    put(n.centre.bits.data(), 32);
    put(&n.first_child, 4);
    put(&n.children, 4);
    put(&n.word, 4);
  }
  put(weight_.data(), weight_.size() * sizeof(float));
  s += content_hash(s);
  write_file_atomic(path, s);
}

Vocabulary Vocabulary::load(const std::filesystem::path& path) {
  const std::string s = read_text_file(path);
  const std::string where = path.string();
  if (s.size() < 8 + 16 + 16 || s.compare(0, 8, "ADQVOC1\n") != 0)
    throw InputError(where, "no ADQVOC1 header", "a vocabulary written by `adequa hoofr train-vocabulary`");
  const std::string body = s.substr(0, s.size() - 16);
  if (content_hash(body) != s.substr(s.size() - 16))
    throw InputError(where, "a content hash that does not match its data", "an intact vocabulary file (regenerate it)");
  Vocabulary v;
  std::size_t off = 8;
  auto get = [&](void* p, std::size_t n) {
    if (off + n > body.size()) throw InputError(where, "a truncated vocabulary", "the node and weight arrays its header declares");
    std::memcpy(p, body.data() + off, n);
    off += n;
  };
  std::int32_t hdr[4];
  get(hdr, sizeof hdr);
  if (hdr[0] < 2 || hdr[1] < 1 || hdr[2] < 1 || hdr[3] < 1)
    throw InputError(where, "header k=" + std::to_string(hdr[0]) + " depth=" + std::to_string(hdr[1]), "k >= 2, depth >= 1, nodes and words > 0");
  v.k_ = hdr[0];
  v.depth_ = hdr[1];
  v.nodes_.resize(std::size_t(hdr[2]));
  for (Node& n : v.nodes_) {
    get(n.centre.bits.data(), 32);
    get(&n.first_child, 4);
    get(&n.children, 4);
    get(&n.word, 4);
  }
  v.weight_.resize(std::size_t(hdr[3]));
  get(v.weight_.data(), v.weight_.size() * sizeof(float));
  v.word_node_.assign(v.weight_.size(), 0);
  for (std::uint32_t i = 0; i < v.nodes_.size(); ++i) {
    const Node& n = v.nodes_[i];
    if (n.children && (n.first_child <= i || n.first_child + n.children > v.nodes_.size()))
      throw InputError(where, "node " + std::to_string(i) + " with children out of range", "a valid tree");
    if (!n.children) {
      if (n.word < 0 || std::size_t(n.word) >= v.word_node_.size())
        throw InputError(where, "leaf " + std::to_string(i) + " with word " + std::to_string(n.word), "a word index below the word count");
      v.word_node_[std::size_t(n.word)] = i;
    }
  }
  return v;
}

void BowDatabase::add(int id, const BowVector& v) {
  vectors_[id] = v;
  for (const auto& [w, x] : v) index_[w].emplace_back(id, x);
}

std::map<int, double> BowDatabase::query(const BowVector& v) const {
  std::map<int, double> acc;
  for (const auto& [w, x] : v) {
    auto it = index_.find(w);
    if (it == index_.end()) continue;
    for (const auto& [id, y] : it->second) acc[id] += std::abs(x) + std::abs(y) - std::abs(x - y);
  }
  for (auto& [id, s] : acc) s *= 0.5;
  return acc;
}

const BowVector* BowDatabase::get(int id) const {
  auto it = vectors_.find(id);
  return it == vectors_.end() ? nullptr : &it->second;
}

std::filesystem::path default_vocabulary_path() { return source_dir() / "algorithms/hoofr/data/hoofr_vocabulary.bin"; }

}  // namespace adequa::hoofr
