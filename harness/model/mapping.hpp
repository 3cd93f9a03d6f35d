#pragma once
// The Mapping noun: block -> unit id, and for splittable blocks the fraction given to each unit.
// JSON: "format": "adequa.mapping/1" with "assignment" {block: unit} and optional "split"
// {block: {unit: fraction}}; other keys (objective, schedule, inputs) are kept as read.
#include <map>
#include <string>

#include "harness/graph/graph.hpp"
#include "harness/model/platform.hpp"

namespace adequa {

struct Mapping {
  std::map<std::string, std::string> assignment;
  std::map<std::string, std::map<std::string, double>> split;
  json extra = json::object();

  // Every block of g is mapped to a unit of p whose kind the block implements; no unknown block.
  void validate(const Graph& g, const Platform& p, const std::string& where = "mapping") const;

  json to_json() const;
  static Mapping from_json(const json& j, const std::string& where);
  static Mapping load(const std::string& path);
};

// A mapping for a mode: "cpu" (every block on the first cpu unit), "multicore" (on the first
// cpu_pool unit where the block implements cpu_pool, else cpu). Returns nullopt for other modes
// (accel mappings are chosen by each algorithm).
Mapping mode_mapping(const std::string& mode, const Graph& g, const Platform& p);

}  // namespace adequa
