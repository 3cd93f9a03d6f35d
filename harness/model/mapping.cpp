#include "harness/model/mapping.hpp"

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa {

void Mapping::validate(const Graph& g, const Platform& p, const std::string& where) const {
  for (const auto& [blk, unit] : assignment) {
    const BlockSpec* b = g.find(blk);
    if (!b) throw InputError(where + ": assignment." + blk, "unknown block \"" + blk + "\"", "a block of graph " + (g.name.empty() ? std::string("") : g.name));
    const UnitSpec* u = p.find_unit(unit);
    if (!u) {
      std::string ids;
      for (const auto& x : p.units) ids += (ids.empty() ? "" : ", ") + x.id;
      throw InputError(where + ": assignment." + blk, "unknown unit \"" + unit + "\"", "a unit of the platform (" + ids + ")");
    }
    if (!b->has_kind(u->kind)) {
      std::string kinds;
      for (const auto& k : b->kinds) kinds += (kinds.empty() ? "" : ", ") + k;
      throw InputError(where + ": assignment." + blk,
                       "unit \"" + unit + "\" of kind " + u->kind + ", which block " + blk + " has no implementation for",
                       "a unit of kind " + kinds);
    }
  }
  for (const auto& b : g.blocks)
    if (!assignment.count(b.id)) throw InputError(where + ": assignment", "no unit for block \"" + b.id + "\"", "every block mapped");
  for (const auto& [blk, parts] : split) {
    const BlockSpec* b = g.find(blk);
    if (!b) throw InputError(where + ": split." + blk, "unknown block", "a block of the graph");
    if (!b->splittable) throw InputError(where + ": split." + blk, "a block that is not splittable", "a splittable block");
    double sum = 0;
    for (const auto& [unit, f] : parts) {
      if (!p.find_unit(unit)) throw InputError(where + ": split." + blk + "." + unit, "unknown unit", "a unit of the platform");
      if (f < 0 || f > 1) throw InputError(where + ": split." + blk + "." + unit, fmt::format("{}", f), "a fraction in [0, 1]");
      sum += f;
    }
    if (std::abs(sum - 1.0) > 1e-6) throw InputError(where + ": split." + blk, fmt::format("fractions summing to {}", sum), "fractions summing to 1");
  }
}

json Mapping::to_json() const {
  json j = extra;
  j["format"] = "adequa.mapping/1";
  j["assignment"] = assignment;
  if (!split.empty()) j["split"] = split;
  return j;
}

Mapping Mapping::from_json(const json& j, const std::string& where) {
  JsonView root(j, where);
  root.require_format("adequa.mapping/1");
  // Other keys are kept as metadata, but a near miss of a key that decides the mapping is refused.
  root.refuse_misspelt({"format", "assignment", "split", "comment"});
  Mapping m;
  JsonView a = root.at("assignment");
  a.require_object();
  for (auto it = j["assignment"].begin(); it != j["assignment"].end(); ++it) m.assignment[it.key()] = a.at(it.key()).get_string();
  if (root.has("split")) {
    JsonView s = root.at("split");
    s.require_object();
    for (auto it = j["split"].begin(); it != j["split"].end(); ++it) {
      JsonView parts = s.at(it.key());
      parts.require_object();
      for (auto pt = it.value().begin(); pt != it.value().end(); ++pt) m.split[it.key()][pt.key()] = parts.at(pt.key()).get_number();
    }
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "format" && it.key() != "assignment" && it.key() != "split") m.extra[it.key()] = it.value();
  return m;
}

Mapping Mapping::load(const std::string& path) { return from_json(load_json_file(path), path); }

Mapping mode_mapping(const std::string& mode, const Graph& g, const Platform& p) {
  const UnitSpec* cpu = p.first_of_kind("cpu");
  const UnitSpec* pool = p.first_of_kind("cpu_pool");
  if (!cpu) throw InputError("platform", "no unit of kind cpu", "a cpu unit for --mode " + mode);
  if (mode != "cpu" && mode != "multicore")
    throw InputError("--mode", "\"" + mode + "\"", "cpu, multicore or accel");
  Mapping m;
  for (const auto& b : g.blocks) {
    if (mode == "multicore" && pool && b.has_kind("cpu_pool"))
      m.assignment[b.id] = pool->id;
    else if (b.has_kind("cpu"))
      m.assignment[b.id] = cpu->id;
    else if (pool && b.has_kind("cpu_pool"))
      m.assignment[b.id] = pool->id;
    else
      throw InputError("graph: block " + b.id, "no cpu implementation", "a cpu or cpu_pool implementation for --mode " + mode);
  }
  return m;
}

}  // namespace adequa
