// The sweep file (adequa.sweep/1): strict reading, expansion into jobs with content-hash ids,
// the plan (sweep.hpp).
#include "harness/sweep/sweep.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "algorithms/synth/synth.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/exec/executor.hpp"
#include "harness/exec/session.hpp"
#include "harness/model/profile.hpp"
#include "harness/report/validate.hpp"
#include "harness/sweep/internal.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/hash.hpp"
#include "harness/util/outdir.hpp"
#include "partitioner/cost/problem.hpp"
#include "partitioner/solve/solver.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

namespace adequa::sweep {
namespace fs = std::filesystem;

// ---- small helpers ---------------------------------------------------------------------------

std::string host_name() {
  char h[256] = {0};
  ::gethostname(h, sizeof h - 1);
  std::string s = h;
  if (auto d = s.find('.'); d != std::string::npos) s.resize(d);
  return s.empty() ? "host" : s;
}

std::string utc_now() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

fs::path self_exe() {
  std::error_code ec;
  std::string p = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) return "adequa";
  // A rebuilt binary replaces the file: the kernel then names the running one "PATH (deleted)";
  // the tasks run the program now at PATH.
  const std::string deleted = " (deleted)";
  if (p.size() > deleted.size() && p.compare(p.size() - deleted.size(), deleted.size(), deleted) == 0) p.resize(p.size() - deleted.size());
  return p;
}

std::vector<std::string> read_lines(const fs::path& p) {
  std::string t = read_text_file(p);
  std::vector<std::string> lines;
  std::size_t a = 0;
  while (a < t.size()) {
    std::size_t b = t.find('\n', a);
    if (b == std::string::npos) b = t.size();
    if (b > a) lines.push_back(t.substr(a, b - a));
    a = b + 1;
  }
  return lines;
}

std::unique_ptr<Algorithm> make_algorithm(const json& spec, const std::string& dataset_folder) {
  const std::string graph = spec.value("graph", "");
  if (!graph.empty()) return std::make_unique<synth::SynthAlgorithm>(Graph::load(graph));
  AlgorithmOptions o;
  o.preset = spec.value("preset", "");
  o.dataset = dataset_folder;
  o.compat = spec.value("compat", "");
  if (std::string e = spec.value("extractor", ""); !e.empty()) o.extra["extractor"] = e;
  return AlgorithmRegistry::instance().get(spec.value("algorithm", "")).create(o);
}

namespace {

synthworld::SynthOptions render_options(const json& r) {
  synthworld::SynthOptions so;
  so.kind = synthworld::parse_rig_kind(r.value("kind", "panoramic"));
  so.frames = r.value("frames", 0);
  so.laps = r.value("laps", 1);
  so.seed = r.value("seed", std::uint64_t(1));
  if (r.contains("speed")) so.speed = r["speed"].get<double>();
  so.lighting = r.value("lighting", std::string("laps"));
  so.width = r.value("width", 0);
  so.height = r.value("height", 0);
  so.rate_hz = r.value("rate_hz", 10.0);
  so.sensor_noise = r.value("sensor_noise", 1.0);
  so.progress = false;
  return so;
}

}  // namespace

void ensure_rendered(const json& dataset) {
  const fs::path dir = dataset.at("folder").get<std::string>();
  std::error_code ec;
  if (fs::exists(dir / "meta.json", ec)) return;
  fs::create_directories(dir.parent_path(), ec);
  const fs::path lockf = dir.string() + ".lock";
  int fd = ::open(lockf.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(lockf.string(), "cannot open the render lock", "a writable output folder");
  while (::flock(fd, LOCK_EX) != 0 && errno == EINTR) {
  }
  struct Unlock {
    int fd;
    ~Unlock() {
      ::flock(fd, LOCK_UN);
      ::close(fd);
    }
  } unlock{fd};
  if (fs::exists(dir / "meta.json", ec)) return;  // rendered by another job while this one waited
  synthworld::SynthOptions so = render_options(dataset.at("render"));
  so.force = true;
  so.validate();
  std::fprintf(stderr, "[sweep] rendering a %s dataset (%d frames, seed %llu) into %s on %s\n",
               dataset["render"].value("kind", "panoramic").c_str(), so.frames, (unsigned long long)so.seed, dir.c_str(),
               host_name().c_str());
  synthworld::generate_dataset(so, dir);
}

// ---- jobs ------------------------------------------------------------------------------------

json Job::line() const { return {{"id", id}, {"index", index}, {"axes", axes}, {"cores", cores}, {"spec", spec}}; }

Job Job::from_line(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("id") || !j.contains("spec") || !j.contains("axes"))
    throw InputError(where, describe(j).substr(0, 80), "a job line {\"id\", \"index\", \"axes\", \"cores\", \"spec\"}");
  Job b;
  b.id = j["id"].get<std::string>();
  b.index = j.value("index", std::size_t(0));
  b.axes = j["axes"];
  b.spec = j["spec"];
  b.cores = j.value("cores", 1);
  return b;
}

fs::path job_dir(const fs::path& out, const std::string& id) { return out / "jobs" / id; }

bool job_complete(const fs::path& out, const std::string& id) {
  std::error_code ec;
  const fs::path f = job_dir(out, id) / "job.json";
  if (!fs::is_regular_file(f, ec)) return false;
  try {
    return load_json_file(f).value("status", "") == "complete";
  } catch (const std::exception&) {
    return false;
  }
}

std::vector<std::string> complete_ids(const fs::path& out) {
  // A result folder is renamed into place only once job.json is written inside it, so the
  // presence of jobs/<id>/job.json is the commit; temporary folders start with a dot.
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out / "jobs", ec)) {
    const std::string n = e.path().filename().string();
    if (n.empty() || n[0] == '.') continue;
    if (fs::is_regular_file(e.path() / "job.json", ec)) ids.push_back(n);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::vector<Job> read_jobs(const fs::path& out) {
  const fs::path f = out / "jobs.jsonl";
  std::error_code ec;
  if (!fs::is_regular_file(f, ec)) throw InputError(f.string(), "no such file", "the plan of the sweep (run `adequa sweep plan FILE` first)");
  std::vector<Job> jobs;
  std::size_t n = 0;
  for (const auto& l : read_lines(f)) {
    ++n;
    jobs.push_back(Job::from_line(parse_json(l, fmt::format("{}:{}", f.string(), n)), fmt::format("{}:{}", f.string(), n)));
  }
  return jobs;
}

// ---- the sweep file --------------------------------------------------------------------------

namespace {

struct Variant {
  std::string algorithm, graph, preset, compat, extractor;  // graph and file presets absolute
  std::string label, preset_label;
  json id_part;  // what enters the id
  bool takes_dataset = true;
  std::string where;  // "algorithms[0]"
};

struct DatasetSpec {
  std::string label, hash, kind;  // kind: folder | panoramic | stereo
  json seed;                      // the render seed, or null
  json spec;                      // {"folder": DIR} or {"render": {...}, "folder": OUT/data/<hash>}
  std::set<std::string> only;     // algorithms it is for ("" = every algorithm that takes a dataset)
  std::string where;
  bool rendered = false;
};

struct PlatformSpec {
  std::string label, hash, where;
  fs::path file;
  Platform platform;
};

struct MappingSpec {
  std::string kind;  // mode | file | all | partitioner
  std::string value; // the mode, the file (absolute)
  std::string where;
  int max = 64;
  std::uint64_t seed = 1;
  json partitioner;  // {"profile", "model", "objective", "solver"}
};

const std::set<std::string> kTopKeys = {"format", "name", "description", "output", "algorithms", "datasets",
                                        "mappings", "platforms", "protocol", "profile", "exclude"};
const std::set<std::string> kAxisKeys = {"algorithm", "preset", "extractor", "compat", "dataset", "seed", "mapping", "platform"};

fs::path resolve(const fs::path& base, const std::string& p) {
  fs::path x(p);
  return (x.is_absolute() ? x : base / x).lexically_normal();
}

std::vector<std::string> strings_of(const JsonView& v, const std::string& key_single, const std::string& key_list) {
  std::vector<std::string> r;
  if (v.has(key_single) && v.has(key_list))
    throw InputError(v.where(key_list), "both \"" + key_single + "\" and \"" + key_list + "\"", "one of them");
  if (v.has(key_single)) r.push_back(v.at(key_single).get_string());
  if (v.has(key_list)) {
    JsonView l = v.at(key_list);
    l.require_array();
    if (l.size() == 0) throw InputError(l.where(), "an empty array", "at least one value (or leave the key out)");
    for (std::size_t i = 0; i < l.size(); ++i) r.push_back(l.at(i).get_string());
  }
  if (r.empty()) r.push_back("");
  return r;
}

std::string stem_label(const std::string& path) { return fs::path(path).stem().string(); }

Platform default_platform() {
  bool opencl = false;
#ifdef ADEQUA_HAVE_OPENCL
  try {
    opencl = !ocl::list_devices().empty();
  } catch (const std::exception&) {
    opencl = false;
  }
#endif
  return Platform::local_default(opencl);
}

// The host cores an OpenCL unit's device computes on: its compute units when it is a CPU device
// (POCL runs kernels on the host's cores), else 1 (the host thread that drives a GPU).
int opencl_host_cores(const UnitSpec& u) {
#ifdef ADEQUA_HAVE_OPENCL
  static const std::vector<ocl::DeviceInfo> devices = [] {
    try {
      return ocl::list_devices();
    } catch (const std::exception&) {
      return std::vector<ocl::DeviceInfo>();
    }
  }();
  const ocl::DeviceInfo* d = nullptr;
  const json& sel = u.device;
  const int pi = sel.contains("platform") && sel["platform"].is_number_integer() ? sel["platform"].get<int>() : 0;
  const int di = sel.contains("device") && sel["device"].is_number_integer() ? sel["device"].get<int>() : 0;
  for (const auto& x : devices) {
    bool by_name = (sel.contains("device") && sel["device"].is_string() && x.device_name.find(sel["device"].get<std::string>()) != std::string::npos) ||
                   (sel.contains("platform") && sel["platform"].is_string() && x.platform_name.find(sel["platform"].get<std::string>()) != std::string::npos);
    if (by_name || (x.platform == pi && x.device == di)) {
      d = &x;
      break;
    }
  }
  if (d && d->type.find("CPU") != std::string::npos) return std::max(1, int(d->compute_units));
#else
  (void)u;
#endif
  return 1;
}

// The cores a job owns: a cpu unit or a GPU's host thread 1, a cpu_pool its threads, a CPU OpenCL
// device (POCL) its compute units;
// under the sync model one block runs at a time (the most any unit needs), under async the units
// run at once (their sum).
int cores_of(const Mapping& m, const Platform& p, const std::string& model) {
  std::set<std::string> used;
  for (const auto& [b, u] : m.assignment) used.insert(u);
  int sum = 0, most = 0;
  for (const auto& u : used) {
    const UnitSpec* s = p.find_unit(u);
    if (!s) continue;
    int c = s->kind == "cpu_pool" ? std::max(1, s->threads) : s->kind == "opencl" ? opencl_host_cores(*s) : 1;
    sum += c;
    most = std::max(most, c);
  }
  return std::max(1, model == "async" ? sum : most);
}

bool excluded_by(const json& ex, const json& axes) {
  for (auto it = ex.begin(); it != ex.end(); ++it) {
    const json& a = axes.contains(it.key()) ? axes[it.key()] : json();
    const json& want = it.value();
    bool match = want.is_array() ? std::find(want.begin(), want.end(), a) != want.end() : a == want;
    if (!match) return false;
  }
  return true;
}

}  // namespace

Sweep load_sweep(const fs::path& file_in, const std::optional<fs::path>& out_override) {
  Sweep s;
  std::error_code ec;
  s.file = fs::absolute(file_in).lexically_normal();
  if (!fs::is_regular_file(s.file, ec)) throw InputError(file_in.string(), "no such file", "a sweep file (adequa.sweep/1)");
  const std::string F = s.file.string();
  const fs::path base = s.file.parent_path();
  s.doc = load_json_file(s.file);
  JsonView root(s.doc, F);
  root.require_object();
  root.require_format("adequa.sweep/1");
  root.allow_only(kTopKeys);
  s.name = root.string_or("name", s.file.stem().string());

  // Output folder.
  if (out_override) s.out = fs::absolute(*out_override).lexically_normal();
  else if (root.has("output")) s.out = resolve(base, root.at("output").get_string());
  else s.out = fs::absolute(fs::path("results") / ("sweep-" + s.name)).lexically_normal();
  {
    const std::string where = out_override ? "--out " + out_override->string() : F + ": output";
    auto st = fs::status(s.out, ec);
    if (fs::exists(st) && !fs::is_directory(st))
      throw InputError(where, fs::is_regular_file(st) ? "a regular file (" + s.out.string() + ")" : "not a folder (" + s.out.string() + ")",
                       "a folder for the sweep's results (absent, or one an earlier sweep wrote)");
    s.out = check_output_folder(s.out, out_override ? "--out" : F + ": output");
  }

  // Protocol.
  ExecOptions eo;
  eo.runs = 3;
  eo.frames = 100;
  eo.warmup = 5;
  json protocol;
  {
    json empty = json::object();
    JsonView p = root.has("protocol") ? root.at("protocol") : JsonView(empty, F, "protocol");
    p.require_object();
    p.allow_only({"runs", "frames", "warmup", "model", "depth"});
    eo.runs = int(p.int_or("runs", eo.runs));
    eo.frames = p.int_or("frames", eo.frames);
    eo.warmup = p.int_or("warmup", eo.warmup);
    eo.model = p.string_or("model", "sync");
    eo.depth = int(p.int_or("depth", 2));
    if (eo.runs < 1) throw InputError(p.where("runs"), std::to_string(eo.runs), "at least 1");
    if (eo.frames < 1) throw InputError(p.where("frames"), std::to_string(eo.frames), "at least 1");
    if (eo.warmup < 0) throw InputError(p.where("warmup"), std::to_string(eo.warmup), "at least 0");
    if (eo.model != "sync" && eo.model != "async") throw InputError(p.where("model"), "\"" + eo.model + "\"", "sync or async");
    if (eo.depth < 1) throw InputError(p.where("depth"), std::to_string(eo.depth), "at least 1");
    protocol = {{"runs", eo.runs}, {"frames", eo.frames}, {"warmup", eo.warmup}, {"model", eo.model}};
    if (eo.model == "async") protocol["depth"] = eo.depth;
  }
  const bool profile = root.bool_or("profile", false);

  // Algorithms.
  std::vector<Variant> variants;
  {
    JsonView a = root.at("algorithms");
    a.require_array();
    if (a.size() == 0) throw InputError(a.where(), "an empty array", "at least one algorithm");
    for (std::size_t i = 0; i < a.size(); ++i) {
      JsonView e = a.at(i);
      e.require_object();
      e.allow_only({"algorithm", "graph", "preset", "presets", "extractor", "extractors", "compat", "label"});
      if (e.has("algorithm") == e.has("graph"))
        throw InputError(e.where(), e.has("algorithm") ? "both \"algorithm\" and \"graph\"" : "neither \"algorithm\" nor \"graph\"",
                         "exactly one: a registered algorithm name or a graph file");
      Variant v0;
      v0.where = e.where();
      v0.compat = e.string_or("compat", "");
      json idp = json::object();
      if (e.has("graph")) {
        v0.graph = resolve(base, e.at("graph").get_string()).string();
        if (!fs::is_regular_file(v0.graph, ec)) throw InputError(e.where("graph"), "no such file (" + v0.graph + ")", "a graph file (adequa.graph/1)");
        try {
          Graph g = Graph::load(v0.graph);
          idp["graph"] = content_hash(g.to_json().dump());
        } catch (const InputError& x) {
          throw InputError(e.where("graph") + ": " + x.what());
        }
        v0.label = e.string_or("label", stem_label(v0.graph));
        v0.takes_dataset = false;
        if (e.has("preset") || e.has("presets") || e.has("extractor") || e.has("extractors"))
          throw InputError(e.where(), "a preset or extractor with a graph file", "none: graph files are synthetic workloads");
      } else {
        v0.algorithm = e.at("algorithm").get_string();
        try {
          AlgorithmRegistry::instance().get(v0.algorithm);
        } catch (const InputError& x) {
          throw InputError(e.where("algorithm") + ": " + x.what());
        }
        v0.label = e.string_or("label", v0.algorithm);
        v0.takes_dataset = v0.algorithm != "synth";
        idp["algorithm"] = v0.algorithm;
      }
      if (!v0.compat.empty()) idp["compat"] = v0.compat;
      for (const auto& preset : strings_of(e, "preset", "presets"))
        for (const auto& extractor : strings_of(e, "extractor", "extractors")) {
          Variant v = v0;
          v.extractor = extractor;
          json id = idp;
          if (!preset.empty()) {
            fs::path pf = resolve(base, preset);
            bool is_file = preset.find('/') != std::string::npos || fs::path(preset).extension() == ".json";
            if (is_file) {
              if (!fs::is_regular_file(pf, ec)) throw InputError(e.where("presets"), "no such preset file (" + pf.string() + ")", "a preset name or JSON file");
              v.preset = pf.string();
              v.preset_label = stem_label(preset);
              id["preset"] = file_hash(pf);
            } else {
              v.preset = preset;
              v.preset_label = preset;
              id["preset"] = "name:" + preset;
            }
          }
          if (!extractor.empty()) id["extractor"] = extractor;
          v.id_part = id;
          variants.push_back(v);
        }
    }
  }

  // Datasets.
  std::vector<DatasetSpec> datasets;
  if (root.has("datasets")) {
    JsonView d = root.at("datasets");
    d.require_array();
    for (std::size_t i = 0; i < d.size(); ++i) {
      JsonView e = d.at(i);
      e.require_object();
      e.allow_only({"folder", "render", "seeds", "for", "label"});
      if (e.has("folder") == e.has("render"))
        throw InputError(e.where(), e.has("folder") ? "both \"folder\" and \"render\"" : "neither \"folder\" nor \"render\"",
                         "a dataset folder or renderer parameters");
      std::set<std::string> only;
      if (e.has("for")) {
        JsonView f = e.at("for");
        f.require_array();
        for (std::size_t k = 0; k < f.size(); ++k) only.insert(f.at(k).get_string());
      }
      if (e.has("folder")) {
        if (e.has("seeds")) throw InputError(e.where("seeds"), "seeds with a dataset folder", "seeds only with \"render\"");
        DatasetSpec ds;
        ds.where = e.where("folder");
        fs::path dir = resolve(base, e.at("folder").get_string());
        if (!fs::exists(dir, ec)) throw InputError(ds.where, "no such folder (" + dir.string() + ")", "an existing dataset folder");
        ds.kind = "folder";
        ds.hash = folder_manifest_hash(dir);
        ds.label = e.string_or("label", dir.filename().string());
        ds.spec = {{"folder", dir.string()}};
        ds.only = only;
        datasets.push_back(ds);
      } else {
        JsonView r = e.at("render");
        r.require_object();
        r.allow_only({"kind", "frames", "laps", "speed", "lighting", "width", "height", "rate_hz", "sensor_noise"});
        json rj = r.value();
        std::string kind = r.string_or("kind", "panoramic");
        if (kind != "panoramic" && kind != "stereo") throw InputError(r.where("kind"), "\"" + kind + "\"", "panoramic or stereo");
        std::vector<std::uint64_t> seeds;
        if (e.has("seeds")) {
          JsonView sv = e.at("seeds");
          sv.require_array();
          if (sv.size() == 0) throw InputError(sv.where(), "an empty array", "at least one seed");
          for (std::size_t k = 0; k < sv.size(); ++k) {
            long long x = sv.at(k).get_int();
            if (x < 0) throw InputError(sv.at(k).where(), std::to_string(x), "a seed >= 0");
            seeds.push_back(std::uint64_t(x));
          }
        } else {
          seeds.push_back(1);
        }
        for (auto seed : seeds) {
          json req = rj;
          req["kind"] = kind;
          req["seed"] = seed;
          try {
            render_options(req).validate();
          } catch (const InputError& x) {
            throw InputError(r.where() + ": " + x.what());
          } catch (const std::exception& x) {
            throw InputError(r.where(), describe(rj), std::string("renderer parameters (") + x.what() + ")");
          }
          DatasetSpec ds;
          ds.where = r.where();
          ds.kind = kind;
          ds.seed = seed;
          ds.hash = content_hash("rendered dataset " + req.dump());
          ds.label = e.string_or("label", fmt::format("{}-{}f", kind, req.value("frames", 0))) + fmt::format("-s{}", seed);
          ds.spec = {{"render", req}, {"folder", (s.out / "data" / ds.hash).string()}};
          ds.rendered = true;
          ds.only = only;
          datasets.push_back(ds);
        }
      }
    }
  }

  // Platforms.
  std::vector<PlatformSpec> platforms;
  {
    std::vector<std::pair<std::string, std::string>> names;  // (value, where)
    if (root.has("platforms")) {
      JsonView p = root.at("platforms");
      p.require_array();
      if (p.size() == 0) throw InputError(p.where(), "an empty array", "at least one platform (\"default\" or a file)");
      for (std::size_t i = 0; i < p.size(); ++i) names.emplace_back(p.at(i).get_string(), p.at(i).where());
    } else {
      names.emplace_back("default", F + ": platforms");
    }
    for (const auto& [name, where] : names) {
      PlatformSpec ps;
      ps.where = where;
      if (name == "default") {
        ps.platform = default_platform();
        ps.label = "default";
      } else {
        fs::path pf = resolve(base, name);
        if (!fs::is_regular_file(pf, ec)) throw InputError(where, "no such file (" + pf.string() + ")", "\"default\" or a platform file");
        try {
          ps.platform = Platform::load(pf.string());
        } catch (const InputError& x) {
          throw InputError(where + ": " + x.what());
        }
        ps.label = stem_label(name);
      }
      ps.hash = content_hash(ps.platform.to_json().dump());
      ps.file = s.out / "platforms" / (ps.hash + ".json");
      platforms.push_back(ps);
    }
  }

  // Mappings.
  std::vector<MappingSpec> mappings;
  {
    if (!root.has("mappings")) throw InputError(root.where("mappings"), "no such key", "\"mappings\": \"all\", a list of files, or {\"modes\", \"files\", \"all\", \"partitioner\"}");
    JsonView m = root.at("mappings");
    auto add_file = [&](const JsonView& v) {
      MappingSpec ms;
      ms.kind = "file";
      ms.where = v.where();
      fs::path mf = resolve(base, v.get_string());
      if (!fs::is_regular_file(mf, ec)) throw InputError(ms.where, "no such file (" + mf.string() + ")", "a mapping file (adequa.mapping/1)");
      ms.value = mf.string();
      mappings.push_back(ms);
    };
    if (m.value().is_string()) {
      if (m.get_string() != "all") m.fail("\"all\", a list of mapping files, or an object");
      mappings.push_back({"all", "", m.where(), 64, 1, json()});
    } else if (m.value().is_array()) {
      if (m.size() == 0) throw InputError(m.where(), "an empty array", "at least one mapping file");
      for (std::size_t i = 0; i < m.size(); ++i) add_file(m.at(i));
    } else {
      m.require_object();
      m.allow_only({"modes", "files", "all", "partitioner"});
      if (m.has("modes")) {
        JsonView l = m.at("modes");
        l.require_array();
        for (std::size_t i = 0; i < l.size(); ++i) {
          std::string mode = l.at(i).get_string();
          if (mode != "cpu" && mode != "multicore" && mode != "accel") throw InputError(l.at(i).where(), "\"" + mode + "\"", "cpu, multicore or accel");
          mappings.push_back({"mode", mode, l.at(i).where(), 0, 0, json()});
        }
      }
      if (m.has("files")) {
        JsonView l = m.at("files");
        l.require_array();
        for (std::size_t i = 0; i < l.size(); ++i) add_file(l.at(i));
      }
      if (m.has("all")) {
        JsonView a = m.at("all");
        MappingSpec ms{"all", "", a.where(), 64, 1, json()};
        if (a.value().is_boolean()) {
          if (!a.get_bool()) ms.kind = "";
        } else {
          a.require_object();
          a.allow_only({"max", "seed"});
          ms.max = int(a.int_or("max", 64));
          ms.seed = std::uint64_t(a.int_or("seed", 1));
          if (ms.max < 1) throw InputError(a.where("max"), std::to_string(ms.max), "at least 1");
        }
        if (!ms.kind.empty()) mappings.push_back(ms);
      }
      if (m.has("partitioner")) {
        JsonView p = m.at("partitioner");
        p.require_object();
        p.allow_only({"profile", "model", "objective", "solver"});
        MappingSpec ms{"partitioner", "", p.where(), 0, 0, json::object()};
        fs::path pf = resolve(base, p.at("profile").get_string());
        if (!fs::is_regular_file(pf, ec)) throw InputError(p.where("profile"), "no such file (" + pf.string() + ")", "a profile file (adequa.profile/1)");
        ms.partitioner = {{"profile", pf.string()}, {"model", p.string_or("model", eo.model)}, {"objective", p.string_or("objective", "latency")},
                          {"solver", p.string_or("solver", "auto")}};
        mappings.push_back(ms);
      }
    }
    if (mappings.empty()) throw InputError(m.where(), "no mapping", "at least one of modes, files, all, partitioner");
    if (profile)
      for (const auto& x : mappings)
        if (x.kind != "mode") throw InputError(x.where, "a " + x.kind + " mapping with \"profile\": true", "modes only (callgrind jobs run `adequa profile --mode`)");
  }

  // Exclusions.
  std::vector<json> exclusions;
  if (root.has("exclude")) {
    JsonView x = root.at("exclude");
    x.require_array();
    for (std::size_t i = 0; i < x.size(); ++i) {
      JsonView e = x.at(i);
      e.require_object();
      e.allow_only(kAxisKeys);
      if (e.size() == 0) throw InputError(e.where(), "an empty object (it would exclude every job)", "at least one axis: value");
      exclusions.push_back(e.value());
    }
  }

  // Expansion (nothing is written before it succeeded, except a dataset the graph needed).

  std::set<std::string> seen;
  for (std::size_t vi = 0; vi < variants.size(); ++vi) {
    const Variant& v = variants[vi];
    std::vector<const DatasetSpec*> ds;
    if (v.takes_dataset) {
      for (const auto& d : datasets) {
        bool fits = d.only.empty() ? (d.kind == "folder" || (d.kind == "panoramic") == (v.algorithm == "ratslam"))
                                   : (d.only.count(v.algorithm) || d.only.count(v.label));
        if (fits) ds.push_back(&d);
      }
      if (ds.empty())
        throw InputError(F + ": datasets", fmt::format("no dataset for algorithm \"{}\" ({})", v.label, v.where),
                         v.algorithm == "ratslam" ? "a dataset folder or {\"render\": {\"kind\": \"panoramic\"}}"
                                                  : "a dataset folder or {\"render\": {\"kind\": \"stereo\"}}");
    } else {
      ds.push_back(nullptr);
    }
    // The graph (and the algorithm, for accel mappings) of this variant: created without a
    // dataset where the algorithm allows it, else on its first folder dataset, else on its first
    // rendered one (rendered now, once; the jobs find it).
    std::unique_ptr<Algorithm> algo;
    json vspec = {{"algorithm", v.algorithm}, {"graph", v.graph}, {"preset", v.preset}, {"compat", v.compat}, {"extractor", v.extractor}};
    try {
      try {
        algo = make_algorithm(vspec, "");
      } catch (const InputError&) {
        const DatasetSpec* first = nullptr;
        for (const auto* d : ds)
          if (d && !d->rendered) first = d;
        if (!first && !ds.empty() && ds[0]) first = ds[0];
        if (!first) throw;
        if (first->rendered) ensure_rendered(first->spec);
        algo = make_algorithm(vspec, first->spec["folder"].get<std::string>());
      }
    } catch (const InputError& x) {
      throw InputError(v.where + ": " + x.what());
    }
    const Graph& g = algo->graph();
    for (const auto* d : ds)
      for (const auto& p : platforms) {
        // The concrete mappings of every mapping spec on this graph and platform.
        struct Concrete {
          std::string label, mode;
          Mapping mapping;
          const MappingSpec* spec;
        };
        std::vector<Concrete> concrete;
        auto axes_of = [&](const std::string& mlabel) {
          json a = {{"algorithm", v.label}, {"preset", v.preset_label}, {"extractor", v.extractor}, {"compat", v.compat},
                    {"dataset", d ? d->label : ""}, {"seed", d ? d->seed : json()}, {"mapping", mlabel}, {"platform", p.label},
                    {"profile", profile}};
          return a;
        };
        for (const auto& ms : mappings) {
          try {
            if (ms.kind == "mode") {
              if (std::any_of(exclusions.begin(), exclusions.end(), [&](const json& e) { return excluded_by(e, axes_of(ms.value)); })) {
                ++s.excluded;
                continue;
              }
              concrete.push_back({ms.value, ms.value, mapping_for_mode(ms.value, *algo, p.platform), &ms});
            } else if (ms.kind == "file") {
              concrete.push_back({"file:" + stem_label(ms.value), "", Mapping::load(ms.value), &ms});
            } else if (ms.kind == "all") {
              auto cand = report::candidate_units(g, p.platform);
              std::uint64_t total = report::count_mappings(cand);
              auto idx = report::sample_indices(total, std::uint64_t(ms.max), ms.seed);
              for (auto i : idx) concrete.push_back({fmt::format("all-{:04d}", i), "", report::mapping_at(g, cand, i), &ms});
            } else if (ms.kind == "partitioner") {
              Profile prof = Profile::load(ms.partitioner["profile"].get<std::string>());
              partition::BuildOptions bo;
              bo.split = false;
              bo.profile_where = ms.partitioner["profile"].get<std::string>();
              partition::Problem prob = partition::build_problem(g, prof, p.platform, bo);
              partition::Options po;
              po.model = partition::parse_model(ms.partitioner["model"].get<std::string>());
              po.objective = partition::parse_objective(ms.partitioner["objective"].get<std::string>());
              std::string solver = ms.partitioner["solver"].get<std::string>();
              po.solver = solver == "auto" ? partition::auto_solver(prob, po) : solver;
              partition::Summary sum = partition::solve(prob, po);
              concrete.push_back({"partitioner", "", partition::to_mapping(prob, sum), &ms});
            }
          } catch (const InputError& x) {
            throw InputError(fmt::format("{} (algorithm \"{}\", platform \"{}\"): {}", ms.where, v.label, p.label, x.what()));
          }
        }
        for (auto& c : concrete) {
          json axes = axes_of(c.label);
          if (std::any_of(exclusions.begin(), exclusions.end(), [&](const json& e) { return excluded_by(e, axes); })) {
            if (c.spec->kind != "mode") ++s.excluded;
            continue;
          }
          try {
            c.mapping.validate(g, p.platform, c.spec->kind == "file" ? c.spec->value : c.label);
            require_executable(c.mapping, c.spec->kind == "file" ? c.spec->value : c.label);
          } catch (const InputError& x) {
            throw InputError(fmt::format("{}: the mapping is not valid for algorithm \"{}\" on platform \"{}\": {}", c.spec->where, v.label,
                                         p.label, x.what()));
          }
          json idj = {{"format", "adequa.sweep-job/1"}, {"variant", v.id_part}, {"dataset", d ? json(d->hash) : json()},
                      {"platform", p.hash}, {"assignment", c.mapping.assignment}, {"protocol", protocol}, {"profile", profile}};
          if (profile) idj["mode"] = c.mode;
          Job job;
          job.id = content_hash(idj.dump());
          if (!seen.insert(job.id).second) {
            ++s.duplicates;
            continue;
          }
          job.index = s.jobs.size();
          job.axes = axes;
          job.cores = cores_of(c.mapping, p.platform, eo.model);
          json spec = vspec;
          spec["dataset"] = d ? d->spec : json();
          if (d && d->kind == "folder") spec["dataset_hash"] = d->hash;
          spec["platform"] = p.file.string();
          spec["mapping"] = {{"assignment", c.mapping.assignment}};
          spec["mode"] = c.mode;
          spec["protocol"] = protocol;
          spec["profile"] = profile;
          if (!v.graph.empty()) spec["graph_hash"] = v.id_part["graph"];
          job.spec = spec;
          s.jobs.push_back(std::move(job));
        }
      }
  }
  if (s.jobs.empty())
    throw InputError(F + ": the grid", fmt::format("0 jobs ({} excluded by \"exclude\")", s.excluded), "at least one job");
  std::error_code mk;
  fs::create_directories(s.out / "platforms", mk);
  if (mk) throw InputError(s.out.string(), "cannot create the output folder (" + mk.message() + ")", "a writable folder");
  for (const auto& p : platforms)
    if (!fs::exists(p.file, ec)) write_file_atomic(p.file, dump_pretty(p.platform.to_json()));
  return s;
}

// ---- the plan --------------------------------------------------------------------------------

json PlanSummary::to_json() const {
  return {{"total", total},
          {"complete", complete},
          {"pending", pending},
          {"estimate",
           {{"job_s", estimate.job_s}, {"core_s", estimate.core_s}, {"known", estimate.known}, {"unknown", estimate.unknown}, {"basis", estimate.basis}}}};
}

namespace {

std::string cost_key(const json& axes) {
  return axes.value("algorithm", "") + "|" + axes.value("preset", "") + "|" + axes.value("extractor", "") + "|" +
         axes.value("dataset", "") + "|" + (axes.value("profile", false) ? "profile" : "run");
}

double frames_of(const json& spec) {
  const json& p = spec["protocol"];
  double per_run = double(p.value("frames", 0) + p.value("warmup", 0));
  return spec.value("profile", false) ? per_run : per_run * p.value("runs", 1);
}

std::string duration_text(double s) {
  if (!std::isfinite(s)) return "unknown";
  if (s < 90) return fmt::format("{:.0f} s", s);
  if (s < 5400) return fmt::format("{:.1f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}

}  // namespace

PlanSummary write_plan(const Sweep& s) {
  PlanSummary p;
  p.total = s.jobs.size();
  auto done = complete_ids(s.out);
  std::set<std::string> done_set(done.begin(), done.end());
  // Earlier results: wall seconds per frame per (algorithm, preset, extractor, dataset, profile),
  // read from at most 1000 of them (an estimate, not an account).
  std::map<std::string, std::pair<double, int>> rate;  // key -> (Σ s/frame, n)
  std::map<std::string, std::pair<double, int>> rate_algo;
  std::size_t read = 0;
  for (const auto& id : done) {
    if (read >= 1000) break;
    try {
      json j = load_json_file(job_dir(s.out, id) / "job.json");
      double fr = j.contains("spec") ? frames_of(j["spec"]) : 0;
      double w = j.value("wall_s", 0.0);
      if (fr > 0 && w > 0) {
        auto& r = rate[cost_key(j["axes"])];
        r.first += w / fr, ++r.second;
        auto& ra = rate_algo[j["axes"].value("algorithm", "") + (j["axes"].value("profile", false) ? "|profile" : "|run")];
        ra.first += w / fr, ++ra.second;
        ++read;
      }
    } catch (const std::exception&) {
    }
  }
  p.estimate.basis = read;
  std::string lines;
  lines.reserve(s.jobs.size() * 600);
  for (const auto& j : s.jobs) {
    lines += j.line().dump();
    lines += '\n';
    if (done_set.count(j.id)) {
      ++p.complete;
      continue;
    }
    ++p.pending;
    p.pending_index.push_back(j.index);
    double per = std::nan("");
    if (auto it = rate.find(cost_key(j.axes)); it != rate.end()) per = it->second.first / it->second.second;
    else if (auto it2 = rate_algo.find(j.axes.value("algorithm", "") + (j.axes.value("profile", false) ? "|profile" : "|run"));
             it2 != rate_algo.end())
      per = it2->second.first / it2->second.second;
    if (std::isfinite(per)) {
      double t = per * frames_of(j.spec);
      p.estimate.job_s += t;
      p.estimate.core_s += t * j.cores;
      ++p.estimate.known;
    } else {
      ++p.estimate.unknown;
    }
  }
  std::error_code ec;
  fs::create_directories(s.out, ec);
  write_file_atomic(s.out / "jobs.jsonl", lines);
  json plan = {{"format", "adequa.sweep-plan/1"}, {"sweep", s.file.string()}, {"name", s.name}, {"created", utc_now()},
               {"jobs", p.total}, {"excluded", s.excluded}, {"duplicates", s.duplicates}, {"summary", p.to_json()},
               {"protocol", s.jobs.front().spec["protocol"]}};
  write_file_atomic(s.out / "plan.json", dump_pretty(plan));
  return p;
}

std::string plan_text(const Sweep& s, const PlanSummary& p) {
  std::string t = fmt::format("sweep {}: {} jobs", s.name, p.total);
  if (s.excluded) t += fmt::format(" ({} excluded)", s.excluded);
  if (s.duplicates) t += fmt::format(" ({} duplicates of other jobs dropped)", s.duplicates);
  t += fmt::format(": {} complete (skipped), {} to run\n", p.complete, p.pending);
  if (p.pending) {
    if (p.estimate.known)
      t += fmt::format("estimated time of the {} jobs to run: {} of job time, {} of CPU time (cores owned x wall), for {} of them "
                       "(from {} earlier results of the same algorithm and dataset)",
                       p.pending, duration_text(p.estimate.job_s), duration_text(p.estimate.core_s), p.estimate.known, p.estimate.basis);
    else
      t += "estimated time: unknown (no earlier result of these algorithms in the output folder)";
    if (p.estimate.known && p.estimate.unknown) t += fmt::format("; {} without an estimate", p.estimate.unknown);
    t += "\n";
  }
  t += fmt::format("jobs: {}\n", (s.out / "jobs.jsonl").string());
  return t;
}

}  // namespace adequa::sweep
