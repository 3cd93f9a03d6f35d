#include "harness/report/plan.hpp"

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa::report {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> strings(const JsonView& v) {
  v.require_array();
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(v.at(i).get_string());
  return out;
}

Study parse_study(const JsonView& v) {
  v.require_object();
  v.allow_only({"id", "algorithm", "preset", "title", "dataset", "options", "modes", "profile", "partition", "growth", "table1_paper",
                "accuracy", "validate", "comment"});
  Study s;
  s.id = v.at("id").get_string();
  s.algorithm = v.at("algorithm").get_string();
  s.preset = v.string_or("preset", "");
  s.title = v.string_or("title", s.algorithm);
  if (v.has("dataset")) {
    JsonView d = v.at("dataset");
    if (d.value().is_string()) s.dataset = d.get_string();
    else {
      d.allow_only({"synth", "comment"});
      JsonView sy = d.at("synth");
      sy.allow_only({"kind", "laps", "seed", "extra_frames"});
      SynthDataset sd;
      sd.kind = sy.at("kind").get_string();
      if (sd.kind != "panoramic" && sd.kind != "stereo") sy.at("kind").fail("\"panoramic\" or \"stereo\"");
      sd.laps = int(sy.int_or("laps", 1));
      sd.seed = std::uint64_t(sy.int_or("seed", 1));
      sd.extra_frames = int(sy.int_or("extra_frames", 0));
      s.synth = sd;
    }
  }
  if (v.has("accuracy")) {
    JsonView a = v.at("accuracy");
    a.allow_only({"gates", "agree_rel", "agree_abs", "comment"});
    if (a.has("agree_rel")) s.accuracy_agree_rel = a.at("agree_rel").get_nonneg_number();
    if (a.has("agree_abs")) s.accuracy_agree_abs = a.at("agree_abs").get_nonneg_number();
    JsonView gs = a.at("gates");
    gs.require_array();
    for (std::size_t i = 0; i < gs.size(); ++i) {
      JsonView g = gs.at(i);
      g.allow_only({"metric", "label", "max", "max_of", "factor", "slack", "required", "comment"});
      AccuracyGate ag;
      ag.metric = g.at("metric").get_string();
      ag.label = g.string_or("label", ag.metric);
      if (g.has("max")) ag.max = g.at("max").get_number();
      ag.max_of = g.string_or("max_of", "");
      if (g.has("factor")) ag.factor = g.at("factor").get_nonneg_number();
      if (g.has("slack")) ag.slack = g.at("slack").get_nonneg_number();
      ag.required = g.bool_or("required", ag.max || !ag.max_of.empty());
      s.accuracy.push_back(ag);
    }
  }
  if (v.has("options")) {
    v.at("options").require_object();
    s.options = v.at("options").value();
  }
  s.modes = v.has("modes") ? strings(v.at("modes")) : std::vector<std::string>{"cpu", "multicore", "accel", "partitioned"};
  for (std::size_t i = 0; i < s.modes.size(); ++i)
    if (s.modes[i] != "cpu" && s.modes[i] != "multicore" && s.modes[i] != "accel" && s.modes[i] != "partitioned")
      v.at("modes").at(i).fail("cpu, multicore, accel or partitioned");
  if (v.has("profile")) {
    JsonView p = v.at("profile");
    p.allow_only({"frames", "quick_frames", "warmup", "enabled"});
    s.profile_frames = int(p.int_or("frames", s.profile_frames));
    s.profile_quick_frames = int(p.int_or("quick_frames", s.profile_quick_frames));
    s.profile_warmup = int(p.int_or("warmup", s.profile_warmup));
    s.profile = p.bool_or("enabled", true);
  }
  if (v.has("validate")) {
    JsonView p = v.at("validate");
    p.allow_only({"runs", "quick_runs", "frames", "quick_frames", "warmup", "quick_warmup", "max_mappings", "quick_max_mappings", "comment"});
    ValidateSpec vs;
    auto positive = [&](const char* key, std::int64_t def, std::int64_t min) {
      std::int64_t x = p.int_or(key, def);
      if (x < min) p.at(key).fail(fmt::format("an integer of at least {}", min));
      return x;
    };
    vs.runs = int(positive("runs", vs.runs, 1));
    vs.quick_runs = int(positive("quick_runs", vs.quick_runs, 1));
    vs.frames = positive("frames", vs.frames, 1);
    vs.quick_frames = positive("quick_frames", vs.quick_frames, 1);
    vs.warmup = positive("warmup", vs.warmup, 0);
    vs.quick_warmup = positive("quick_warmup", vs.quick_warmup, 0);
    vs.max_mappings = int(positive("max_mappings", vs.max_mappings, 1));
    vs.quick_max_mappings = int(positive("quick_max_mappings", vs.quick_max_mappings, 1));
    s.validate = vs;
  }
  if (v.has("partition")) {
    JsonView p = v.at("partition");
    p.allow_only({"model", "objective"});
    s.partition_model = p.string_or("model", "sync");
    s.partition_objective = p.string_or("objective", "latency");
  }
  if (v.has("growth")) {
    JsonView g = v.at("growth");
    g.allow_only({"file", "array", "frame_key", "count_key", "label", "mode"});
    GrowthSpec gs;
    gs.file = g.at("file").get_string();
    gs.array = g.at("array").get_string();
    gs.frame_key = g.at("frame_key").get_string();
    gs.count_key = g.string_or("count_key", "");
    gs.label = g.string_or("label", gs.array);
    gs.mode = g.string_or("mode", "cpu");
    s.growth = gs;
  }
  if (v.has("table1_paper")) {
    JsonView t = v.at("table1_paper");
    t.allow_only({"source", "groups"});
    s.table1_source = t.string_or("source", "Table I");
    JsonView gs = t.at("groups");
    gs.require_array();
    for (std::size_t i = 0; i < gs.size(); ++i) {
      JsonView r = gs.at(i);
      r.allow_only({"group", "paper_group", "cpu", "reads", "writes"});
      s.table1_paper.push_back({r.at("group").get_string(), r.string_or("paper_group", r.at("group").get_string()), r.at("cpu").get_number(),
                                r.at("reads").get_number(), r.at("writes").get_number()});
    }
  }
  return s;
}

TableSpec parse_table(const JsonView& v, const Plan& plan) {
  v.allow_only({"id", "title", "study", "paper_profile", "paper_platform", "note", "columns", "accelerations", "rows", "measured_here"});
  TableSpec t;
  t.measured_here = v.bool_or("measured_here", true);
  t.id = v.at("id").get_string();
  t.title = v.string_or("title", "");
  t.study = v.at("study").get_string();
  plan.study(t.study);  // must exist
  t.paper_profile = v.string_or("paper_profile", "");
  t.paper_platform = v.string_or("paper_platform", "");
  t.note = v.string_or("note", "");
  JsonView cols = v.at("columns");
  cols.require_array();
  for (std::size_t i = 0; i < cols.size(); ++i) {
    JsonView c = cols.at(i);
    c.allow_only({"mode", "paper_kind", "label"});
    t.columns.push_back({c.at("mode").get_string(), c.string_or("paper_kind", ""), c.string_or("label", c.at("mode").get_string())});
  }
  auto has_col = [&](const std::string& m) {
    for (const auto& c : t.columns)
      if (c.mode == m) return true;
    return false;
  };
  if (v.has("accelerations")) {
    JsonView as = v.at("accelerations");
    as.require_array();
    for (std::size_t i = 0; i < as.size(); ++i) {
      JsonView a = as.at(i);
      a.allow_only({"of", "vs", "label", "printed"});
      AccelColumn ac;
      ac.of = a.at("of").get_string();
      ac.vs = a.at("vs").get_string();
      if (!has_col(ac.of)) a.at("of").fail("a mode among this table's columns");
      if (!has_col(ac.vs)) a.at("vs").fail("a mode among this table's columns");
      ac.label = a.string_or("label", "acceleration %");
      if (a.has("printed")) {
        JsonView p = a.at("printed");
        if (p.value().is_string()) {
          if (p.get_string() != "profile") p.fail("\"profile\" or an object {paper block: printed %}");
          ac.printed_from_profile = true;
        } else {
          p.require_object();
          for (auto it = p.value().begin(); it != p.value().end(); ++it) ac.printed[it.key()] = p.at(it.key()).get_number();
        }
      }
      t.accels.push_back(ac);
    }
  }
  JsonView rows = v.at("rows");
  rows.require_array();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    JsonView r = rows.at(i);
    r.allow_only({"label", "group", "paper_block", "blocks"});
    TableRowSpec rs;
    rs.label = r.at("label").get_string();
    rs.group = r.string_or("group", "");
    rs.paper_block = r.string_or("paper_block", "");
    rs.blocks = strings(r.at("blocks"));
    if (rs.blocks.empty()) r.at("blocks").fail("at least one block");
    t.rows.push_back(rs);
  }
  return t;
}

}  // namespace

const Study& Plan::study(const std::string& id) const {
  std::string names;
  for (const auto& s : studies) {
    if (s.id == id) return s;
    names += (names.empty() ? "" : ", ") + s.id;
  }
  throw InputError(file.string() + ": studies", "no study \"" + id + "\"", "one of: " + names);
}

fs::path Plan::resolve(const std::string& p) const {
  fs::path x(p);
  return x.is_absolute() ? x : base / x;
}

Plan plan_from_json(const json& j, const std::string& where, const fs::path& base) {
  JsonView v(j, where);
  v.require_object();
  v.require_format("adequa.reproduce-plan/1");
  v.allow_only({"format", "comment", "protocol", "studies", "tables", "paper_partitions"});
  Plan p;
  p.file = where;
  p.base = base;
  if (v.has("protocol")) {
    JsonView pr = v.at("protocol");
    pr.allow_only({"runs", "frames", "warmup", "quick_runs", "quick_frames", "quick_warmup", "comment"});
    p.protocol.runs = int(pr.int_or("runs", 20));
    p.protocol.frames = pr.int_or("frames", 1000);
    p.protocol.warmup = pr.int_or("warmup", 10);
    p.protocol.quick_runs = int(pr.int_or("quick_runs", 2));
    p.protocol.quick_frames = pr.int_or("quick_frames", 100);
    p.protocol.quick_warmup = pr.int_or("quick_warmup", 2);
  }
  JsonView ss = v.at("studies");
  ss.require_array();
  for (std::size_t i = 0; i < ss.size(); ++i) {
    Study s = parse_study(ss.at(i));
    for (const auto& o : p.studies)
      if (o.id == s.id) ss.at(i).at("id").fail("a study id not used before");
    p.studies.push_back(std::move(s));
  }
  if (v.has("tables")) {
    JsonView ts = v.at("tables");
    ts.require_array();
    for (std::size_t i = 0; i < ts.size(); ++i) p.tables.push_back(parse_table(ts.at(i), p));
  }
  if (v.has("paper_partitions")) {
    JsonView ps = v.at("paper_partitions");
    ps.require_array();
    for (std::size_t i = 0; i < ps.size(); ++i) {
      JsonView x = ps.at(i);
      x.allow_only({"name", "graph", "profile", "platform", "paper_mapping", "models"});
      PaperPartition pp;
      pp.name = x.at("name").get_string();
      pp.graph = x.at("graph").get_string();
      pp.profile = x.at("profile").get_string();
      pp.platform = x.at("platform").get_string();
      pp.paper_mapping = x.string_or("paper_mapping", "");
      if (x.has("models")) pp.models = strings(x.at("models"));
      p.paper_partitions.push_back(pp);
    }
  }
  return p;
}

Plan load_plan(const fs::path& file, const fs::path& base) { return plan_from_json(load_json_file(file), file.string(), base); }

}  // namespace adequa::report
