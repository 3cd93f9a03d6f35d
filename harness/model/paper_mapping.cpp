#include "harness/model/paper_mapping.hpp"

#include "harness/util/error.hpp"
#include "harness/util/plot.hpp"

namespace adequa {

std::filesystem::path paper_mapping_file(const std::string& algorithm) {
  return source_dir() / "profiles" / "paper" / (algorithm + "-paper.mapping.json");
}

namespace {
std::string kind_of_unit(const Mapping& m, const std::string& unit, const std::string& where) {
  const json& kinds = m.extra.value("unit_kinds", json::object());
  if (!kinds.is_object() || !kinds.contains(unit) || !kinds[unit].is_string())
    throw InputError(where + ": unit_kinds", "no kind for unit \"" + unit + "\"", "\"unit_kinds\": {\"" + unit + "\": \"cpu\" | \"cpu_pool\" | \"accelerator\"}");
  return kinds[unit].get<std::string>();
}
const UnitSpec* unit_of_kind(const Platform& p, const std::string& kind) {
  if (kind != kAcceleratorKind) return p.first_of_kind(kind);
  if (const UnitSpec* u = p.first_of_kind("opencl")) return u;
  return p.first_of_kind("cuda");
}
}  // namespace

std::optional<Mapping> retarget_by_kind(const Mapping& m, const Graph& g, const Platform& target, const std::string& where) {
  Mapping out;
  out.extra = {{"comment", "retargeted by unit kind from " + where}, {"source", where}};
  for (const BlockSpec& b : g.blocks) {
    auto it = m.assignment.find(b.id);
    if (it == m.assignment.end()) throw InputError(where + ": assignment", "no unit for block \"" + b.id + "\"", "every block of the executable graph");
    const std::string kind = kind_of_unit(m, it->second, where);
    const UnitSpec* u = unit_of_kind(target, kind);
    if (!u) {
      if (kind == kAcceleratorKind) return std::nullopt;
      throw InputError(where + ": assignment." + b.id, "kind " + kind + ", which platform " + target.name + " has no unit of", "a platform with a " + kind + " unit");
    }
    if (!b.has_kind(u->kind))
      throw InputError(where + ": assignment." + b.id, "unit kind " + u->kind + ", which block " + b.id + " has no implementation of in this build",
                       "a kind the block implements");
    out.assignment[b.id] = u->id;
  }
  out.validate(g, target, where);
  return out;
}

Mapping to_paper_graph(const Mapping& m, const Graph& pg, const std::string& where) {
  const json& pb = m.extra.value("paper_blocks", json::object());
  Mapping out;
  for (const BlockSpec& b : pg.blocks) {
    if (!pb.contains(b.id) || !pb[b.id].is_array() || pb[b.id].empty())
      throw InputError(where + ": paper_blocks", "no executable blocks for the paper's block \"" + b.id + "\"", "\"" + b.id + "\": [block ids]");
    std::string unit;
    for (const json& e : pb[b.id]) {
      if (!e.is_string()) throw InputError(where + ": paper_blocks." + b.id, describe(e), "block ids (strings)");
      auto it = m.assignment.find(e.get<std::string>());
      if (it == m.assignment.end()) throw InputError(where + ": paper_blocks." + b.id, "block \"" + e.get<std::string>() + "\" not in the assignment", "an assigned block");
      if (!unit.empty() && unit != it->second)
        throw InputError(where + ": paper_blocks." + b.id, "its blocks on different units (" + unit + ", " + it->second + ")", "one unit per paper block");
      unit = it->second;
    }
    out.assignment[b.id] = unit;
  }
  return out;
}

std::optional<Mapping> paper_accel_mapping(const std::string& algorithm, const Graph& g, const Platform& target) {
  const std::filesystem::path f = paper_mapping_file(algorithm);
  return retarget_by_kind(Mapping::load(f.string()), g, target, f.string());
}

}  // namespace adequa
