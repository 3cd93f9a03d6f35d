#include "harness/model/platform.hpp"

#include <algorithm>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "harness/graph/graph.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {

const UnitSpec* Platform::find_unit(const std::string& id) const {
  for (const auto& u : units)
    if (u.id == id) return &u;
  return nullptr;
}

const UnitSpec& Platform::unit(const std::string& id) const {
  if (auto* u = find_unit(id)) return *u;
  std::string ids;
  for (const auto& u : units) ids += (ids.empty() ? "" : ", ") + u.id;
  throw InputError(name.empty() ? "platform" : name, "no unit \"" + id + "\"", "one of: " + ids);
}

const LinkSpec* Platform::link(const std::string& from, const std::string& to) const {
  for (const auto& l : links)
    if (l.from == from && l.to == to) return &l;
  return nullptr;
}

std::vector<std::string> Platform::memory_spaces() const {
  std::vector<std::string> out;
  for (const auto& u : units)
    if (std::find(out.begin(), out.end(), u.memory) == out.end()) out.push_back(u.memory);
  return out;
}

double Platform::transfer_ms(const std::string& from, const std::string& to, std::uint64_t bytes) const {
  if (from == to) return 0.0;
  const LinkSpec* l = link(from, to);
  if (!l) throw InputError(name.empty() ? "platform" : name, "no link " + from + " -> " + to, "a link between the two memory spaces");
  return l->latency_us * 1e-3 + double(bytes) / (l->bandwidth_gbps * 1e9) * 1e3;
}

const UnitSpec* Platform::first_of_kind(const std::string& kind) const {
  for (const auto& u : units)
    if (u.kind == kind) return &u;
  return nullptr;
}

void Platform::validate(const std::string& where) const {
  if (units.empty()) throw InputError(where + ": units", "no units", "at least one unit");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < units.size(); ++i) {
    const auto& u = units[i];
    std::string w = fmt::format("{}: units[{}]", where, i);
    if (u.id.empty()) throw InputError(w + ".id", "an empty id", "a unit id");
    if (!ids.insert(u.id).second) throw InputError(w + ".id", "duplicate unit id \"" + u.id + "\"", "unique unit ids");
    check_name(w + ".id", "unit id", u.id);
    check_name(w + ".memory", "memory space", u.memory);
    if (u.kind.empty()) throw InputError(w + ".kind", "an empty kind", "a unit kind (cpu, cpu_pool, opencl)");
    if (u.memory.empty()) throw InputError(w + ".memory", "an empty memory space", "a memory space name");
    if (u.threads < 1) throw InputError(w + ".threads", std::to_string(u.threads), "threads >= 1");
    if (u.threads > kMaxThreads) throw InputError(w + ".threads", std::to_string(u.threads), fmt::format("threads in [1, {}]", kMaxThreads));
    if (u.power_active_w < 0 || u.power_idle_w < 0) throw InputError(w + ".power_w", "a negative power", "watts >= 0");
  }
  auto spaces = memory_spaces();
  for (std::size_t i = 0; i < links.size(); ++i) {
    const auto& l = links[i];
    std::string w = fmt::format("{}: links[{}]", where, i);
    if (std::find(spaces.begin(), spaces.end(), l.from) == spaces.end())
      throw InputError(w + ".from", "memory space \"" + l.from + "\" that no unit uses", "a memory space of a unit");
    if (std::find(spaces.begin(), spaces.end(), l.to) == spaces.end())
      throw InputError(w + ".to", "memory space \"" + l.to + "\" that no unit uses", "a memory space of a unit");
    if (l.latency_us < 0) throw InputError(w + ".latency_us", fmt::format("{}", l.latency_us), "a latency >= 0");
    if (!(l.latency_us <= kMaxLatencyUs)) throw InputError(w + ".latency_us", fmt::format("{}", l.latency_us), fmt::format("a latency in [0, {}] µs", kMaxLatencyUs));
    if (!(l.bandwidth_gbps > 0)) throw InputError(w + ".bandwidth_gbps", fmt::format("{}", l.bandwidth_gbps), "a bandwidth > 0");
    // A denormal or tiny bandwidth passed "> 0" and turned every transfer time into inf (issue 23).
    if (!(l.bandwidth_gbps >= kMinBandwidthGbps && l.bandwidth_gbps <= kMaxBandwidthGbps))
      throw InputError(w + ".bandwidth_gbps", fmt::format("{}", l.bandwidth_gbps),
                       fmt::format("a bandwidth in [{}, {}] GB/s", kMinBandwidthGbps, kMaxBandwidthGbps));
  }
  // Every pair of spaces must be connected both ways, directly.
  for (const auto& a : spaces)
    for (const auto& b : spaces)
      if (a != b && !link(a, b))
        throw InputError(where + ": links", "no link from memory space \"" + a + "\" to \"" + b + "\"",
                         "a link (latency_us, bandwidth_gbps) for each direction between memory spaces");
}

json Platform::to_json() const {
  json j;
  j["format"] = "adequa.platform/1";
  if (!name.empty()) j["name"] = name;
  j["units"] = json::array();
  for (const auto& u : units) {
    json ju{{"id", u.id}, {"kind", u.kind}, {"memory", u.memory}};
    if (u.threads != 1) ju["threads"] = u.threads;
    if (u.power_active_w || u.power_idle_w) ju["power_w"] = {{"active", u.power_active_w}, {"idle", u.power_idle_w}};
    if (!u.device.empty()) ju["device"] = u.device;
    j["units"].push_back(ju);
  }
  j["links"] = json::array();
  for (const auto& l : links)
    j["links"].push_back({{"from", l.from}, {"to", l.to}, {"latency_us", l.latency_us}, {"bandwidth_gbps", l.bandwidth_gbps}});
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  return j;
}

Platform Platform::from_json(const json& j, const std::string& where) {
  JsonView root(j, where);
  root.require_format("adequa.platform/1");
  root.refuse_misspelt({"format", "name", "units", "links", "comment", "calibration"});
  Platform p;
  p.name = root.string_or("name", "");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "format" && it.key() != "name" && it.key() != "units" && it.key() != "links") p.extra[it.key()] = it.value();
  JsonView us = root.at("units");
  us.require_array();
  for (std::size_t i = 0; i < us.size(); ++i) {
    JsonView u = us.at(i);
    u.allow_only({"id", "kind", "memory", "threads", "power_w", "device", "comment"});
    UnitSpec s;
    s.id = u.at("id").get_string();
    s.kind = u.at("kind").get_string();
    s.memory = u.at("memory").get_string();
    const long long threads = u.int_or("threads", 1);
    if (threads > kMaxThreads || threads < -kMaxThreads) u.at("threads").fail(fmt::format("threads in [1, {}]", kMaxThreads));
    s.threads = int(threads);
    if (u.has("power_w")) {
      JsonView pw = u.at("power_w");
      if (pw.value().is_number()) {
        s.power_active_w = pw.get_nonneg_number();
      } else {
        pw.allow_only({"active", "idle"});
        s.power_active_w = pw.has("active") ? pw.at("active").get_nonneg_number() : 0;
        s.power_idle_w = pw.has("idle") ? pw.at("idle").get_nonneg_number() : 0;
      }
    }
    if (u.has("device")) s.device = u.at("device").value();
    p.units.push_back(std::move(s));
  }
  if (root.has("links")) {
    JsonView ls = root.at("links");
    ls.require_array();
    for (std::size_t i = 0; i < ls.size(); ++i) {
      JsonView l = ls.at(i);
      l.allow_only({"from", "to", "latency_us", "bandwidth_gbps", "comment"});
      LinkSpec s;
      s.from = l.at("from").get_string();
      s.to = l.at("to").get_string();
      s.latency_us = l.at("latency_us").get_number();
      s.bandwidth_gbps = l.at("bandwidth_gbps").get_number();
      p.links.push_back(s);
    }
  }
  p.validate(where);
  return p;
}

Platform Platform::load(const std::string& path) { return from_json(load_json_file(path), path); }
void Platform::save(const std::string& path) const { write_file_atomic(path, dump_pretty(to_json())); }

Platform Platform::local_default(bool with_opencl) {
  Platform p;
  p.name = "local-default";
  unsigned hc = std::max(1u, std::thread::hardware_concurrency());
  p.units.push_back({"cpu0", "cpu", "host", 1, 0, 0, json::object()});
  p.units.push_back({"pool0", "cpu_pool", "host", int(hc), 0, 0, json::object()});
  if (with_opencl) {
    p.units.push_back({"ocl0", "opencl", "ocl0", 1, 0, 0, json{{"platform", 0}, {"device", 0}}});
    // Nominal figures until `adequa calibrate` measures them.
    p.links.push_back({"host", "ocl0", 20.0, 5.0});
    p.links.push_back({"ocl0", "host", 20.0, 5.0});
  }
  return p;
}

}  // namespace adequa
