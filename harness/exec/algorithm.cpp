#include "harness/exec/algorithm.hpp"

#include "harness/util/error.hpp"

namespace adequa {

AlgorithmRegistry& AlgorithmRegistry::instance() {
  static AlgorithmRegistry r;
  return r;
}

void AlgorithmRegistry::add(AlgorithmInfo info) { algos_[info.name] = std::move(info); }

const AlgorithmInfo& AlgorithmRegistry::get(const std::string& name) const {
  auto it = algos_.find(name);
  if (it == algos_.end()) {
    std::string ns;
    for (const auto& [n, a] : algos_) ns += (ns.empty() ? "" : ", ") + n;
    throw InputError("--algorithm", "\"" + name + "\"", "one of: " + ns);
  }
  return it->second;
}

std::vector<std::string> AlgorithmRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [n, a] : algos_) out.push_back(n);
  return out;
}

}  // namespace adequa
