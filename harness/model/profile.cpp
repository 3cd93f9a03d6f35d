#include "harness/model/profile.hpp"

#include <algorithm>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {

json Profile::to_json() const {
  json j;
  j["format"] = "adequa.profile/1";
  if (!events.empty()) j["events"] = events;
  j["blocks"] = json::object();
  for (const auto& [id, b] : blocks) {
    json jb = b.extra;
    if (!b.group.empty()) jb["group"] = b.group;
    if (!b.time_ms.empty()) {
      json t = json::object();
      for (const auto& [kind, e] : b.time_ms) {
        json te = e.detail;
        te["mean"] = e.mean;
        te["std"] = e.std;
        te["n"] = e.n;
        if (e.estimated) te["estimated"] = true;
        t[kind] = te;
      }
      jb["time_ms"] = t;
    }
    if (!b.events.empty()) jb["events"] = b.events;
    if (!b.functions.empty()) jb["functions"] = b.functions;
    if (b.calls) jb["calls"] = b.calls;
    if (b.activation != 1.0) jb["activation"] = b.activation;
    if (b.io) jb["io"] = true;
    j["blocks"][id] = jb;
  }
  j["meta"] = meta;
  return j;
}

static std::map<std::string, std::uint64_t> event_map(const JsonView& v) {
  std::map<std::string, std::uint64_t> out;
  v.require_object();
  for (auto it = v.value().begin(); it != v.value().end(); ++it) {
    long long n = v.at(it.key()).get_int();
    if (n < 0) v.at(it.key()).fail("an event count >= 0");
    out[it.key()] = std::uint64_t(n);
  }
  return out;
}

Profile Profile::from_json(const json& j, const std::string& where) {
  JsonView root(j, where);
  root.require_format("adequa.profile/1");
  Profile p;
  if (root.has("events")) {
    JsonView ev = root.at("events");
    ev.require_array();
    for (std::size_t i = 0; i < ev.size(); ++i) {
      std::string name = ev.at(i).get_string();
      if (std::find(p.events.begin(), p.events.end(), name) != p.events.end())
        throw InputError(ev.at(i).where(), "event \"" + name + "\" a second time", "each event named once");
      p.events.push_back(std::move(name));
    }
  }
  if (root.has("meta")) p.meta = root.at("meta").value();
  JsonView bl = root.at("blocks");
  bl.require_object();
  for (auto it = j["blocks"].begin(); it != j["blocks"].end(); ++it) {
    JsonView b = bl.at(it.key());
    b.require_object();
    BlockProfile bp;
    for (auto kv = it.value().begin(); kv != it.value().end(); ++kv) {
      const std::string& k = kv.key();
      if (k == "group") bp.group = b.at(k).get_string();
      else if (k == "time_ms") {
        JsonView t = b.at(k);
        t.require_object();
        for (auto tk = kv.value().begin(); tk != kv.value().end(); ++tk) {
          JsonView e = t.at(tk.key());
          TimeEstimate te;
          if (e.value().is_number()) {
            te.mean = e.get_number();
            if (te.mean < 0) e.fail("a time >= 0");
            if (te.mean > kMaxTimeMs) e.get_number_in(0, kMaxTimeMs, "a time in ms");
            te.n = 1;
          } else {
            e.require_object();
            te.mean = e.at("mean").get_number();
            if (te.mean < 0) e.at("mean").fail("a time >= 0");
            if (te.mean > kMaxTimeMs) e.at("mean").get_number_in(0, kMaxTimeMs, "a time in ms");
            if (e.has("std")) te.std = e.at("std").get_number_in(0, kMaxTimeMs, "a standard deviation in ms");
            long long n = e.int_or("n", 1);
            if (n < 0) e.at("n").fail("a count >= 0");
            te.n = std::size_t(n);
            te.estimated = e.bool_or("estimated", false);
            for (auto d = tk.value().begin(); d != tk.value().end(); ++d)
              if (d.key() != "mean" && d.key() != "std" && d.key() != "n" && d.key() != "estimated") te.detail[d.key()] = d.value();
          }
          bp.time_ms[tk.key()] = te;
        }
      } else if (k == "events") bp.events = event_map(b.at(k));
      else if (k == "functions") {
        JsonView f = b.at(k);
        f.require_object();
        for (auto fk = kv.value().begin(); fk != kv.value().end(); ++fk) bp.functions[fk.key()] = event_map(f.at(fk.key()));
      } else if (k == "calls") {
        long long n = b.at(k).get_int();
        if (n < 0) b.at(k).fail("a count >= 0");
        bp.calls = std::uint64_t(n);
      } else if (k == "activation") {
        bp.activation = b.at(k).get_number();
        if (bp.activation <= 0 || bp.activation > 1) b.at(k).fail("a fraction in (0, 1]");
      } else if (k == "io") bp.io = b.at(k).get_bool();
      else bp.extra[k] = kv.value();
    }
    p.blocks[it.key()] = std::move(bp);
  }
  return p;
}

Profile Profile::load(const std::string& path) { return from_json(load_json_file(path), path); }
void Profile::save(const std::string& path) const { write_file_atomic(path, dump_pretty(to_json())); }

}  // namespace adequa
