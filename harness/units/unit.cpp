#include "harness/units/unit.hpp"

#include "harness/util/error.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

namespace adequa {

UnitRegistry& UnitRegistry::instance() {
  static UnitRegistry reg = [] {
    UnitRegistry r;
    r.add("cpu", [](const UnitSpec& s, std::shared_ptr<MemorySpace> m) { return std::make_unique<Unit>(s, std::move(m)); });
    r.add("cpu_pool", [](const UnitSpec& s, std::shared_ptr<MemorySpace> m) { return std::make_unique<CpuPoolUnit>(s, std::move(m)); });
#ifdef ADEQUA_HAVE_OPENCL
    ocl::register_unit_kind(r);
#endif
    return r;
  }();
  return reg;
}

void UnitRegistry::add(const std::string& kind, UnitFactory unit, SpaceFactory space) {
  entries_[kind] = Entry{std::move(unit), std::move(space)};
}

bool UnitRegistry::has(const std::string& kind) const { return entries_.count(kind) > 0; }

std::vector<std::string> UnitRegistry::kinds() const {
  std::vector<std::string> out;
  for (const auto& [k, e] : entries_) out.push_back(k);
  return out;
}

std::vector<std::unique_ptr<Unit>> UnitRegistry::make_units(const Platform& p, const std::set<std::string>* only) const {
  std::map<std::string, std::shared_ptr<MemorySpace>> spaces;
  // Host memory first: any space read by a CPU unit is host memory.
  for (const auto& u : p.units)
    if ((u.kind == "cpu" || u.kind == "cpu_pool") && !spaces.count(u.memory)) spaces[u.memory] = std::make_shared<HostMemory>(u.memory);
  std::vector<std::unique_ptr<Unit>> units;
  for (const auto& u : p.units) {
    if (only && !only->count(u.id)) continue;
    auto it = entries_.find(u.kind);
    if (it == entries_.end()) {
      std::string ks;
      for (const auto& [k, e] : entries_) ks += (ks.empty() ? "" : ", ") + k;
      throw InputError((p.name.empty() ? std::string("platform") : p.name) + ": unit " + u.id, "kind \"" + u.kind + "\" not available in this build",
                       "one of: " + ks);
    }
    if (!spaces.count(u.memory)) {
      if (it->second.space)
        spaces[u.memory] = it->second.space(u);
      else
        spaces[u.memory] = std::make_shared<HostMemory>(u.memory);
    }
    units.push_back(it->second.unit(u, spaces[u.memory]));
  }
  return units;
}

}  // namespace adequa
