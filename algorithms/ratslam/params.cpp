#include "algorithms/ratslam/params.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <algorithm>
#include <functional>
#include <mutex>
#include <set>

#include "harness/util/error.hpp"
#include "harness/util/plot.hpp"

namespace adequa::ratslam {
namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "adequa.ratslam-preset/1";

// One preset key: how to read it into a Config and how to write it back.
struct Key {
  std::string name;
  std::function<void(Config&, const JsonView&)> read;
  std::function<json(const Config&)> write;
};

template <class Group>
Key int_key(std::string name, Group Config::*g, int Group::*f, long long lo, long long hi, const char* expected) {
  return {name,
          [=](Config& c, const JsonView& v) {
            long long x = v.get_int();
            if (x < lo || x > hi) v.fail(expected);
            (c.*g).*f = int(x);
          },
          [=](const Config& c) { return json((c.*g).*f); }};
}

template <class Group>
Key num_key(std::string name, Group Config::*g, double Group::*f, double lo, double hi, bool lo_open, const char* expected) {
  return {name,
          [=](Config& c, const JsonView& v) {
            double x = v.get_number();
            if (x < lo || x > hi || (lo_open && x == lo)) v.fail(expected);
            (c.*g).*f = x;
          },
          [=](const Config& c) { return json((c.*g).*f); }};
}

// Crop bounds: −1 (the full size) or a pixel index >= 0.
template <class Group>
Key crop_max_key(std::string name, Group Config::*g, int Group::*f) {
  return int_key(std::move(name), g, f, -1, 1 << 20, "-1 (full size) or a pixel index > the crop minimum");
}

const std::vector<Key>& keys() {
  using C = Config;
  static const std::vector<Key> k = [] {
    std::vector<Key> v;
    const long long big = 1 << 20;
    // Local view (§2).
    v.push_back(int_key("image_crop_x_min", &C::lv, &LocalViewParams::crop_x_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("image_crop_x_max", &C::lv, &LocalViewParams::crop_x_max));
    v.push_back(int_key("image_crop_y_min", &C::lv, &LocalViewParams::crop_y_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("image_crop_y_max", &C::lv, &LocalViewParams::crop_y_max));
    v.push_back(int_key("template_x_size", &C::lv, &LocalViewParams::template_x, 1, 4096, "an integer in [1, 4096]"));
    v.push_back(int_key("template_y_size", &C::lv, &LocalViewParams::template_y, 1, 4096, "an integer in [1, 4096]"));
    v.push_back({"vt_panoramic", [](C& c, const JsonView& j) { c.lv.panoramic = j.get_bool(); },
                 [](const C& c) { return json(c.lv.panoramic); }});
    v.push_back(int_key("vt_shift_match", &C::lv, &LocalViewParams::shift_match, 0, 4096, "an integer >= 0"));
    v.push_back(int_key("vt_step_match", &C::lv, &LocalViewParams::step_match, 1, 4096, "an integer >= 1"));
    v.push_back(num_key("vt_match_threshold", &C::lv, &LocalViewParams::match_threshold, 0, 1, false, "a number in [0, 1]"));
    v.push_back(num_key("vt_normalisation", &C::lv, &LocalViewParams::global_normalisation, 0, 1e6, false, "a number >= 0 (0 = off)"));
    v.push_back(int_key("vt_patch_normalise", &C::lv, &LocalViewParams::patch_normalise, 0, 1024, "an integer radius >= 0 (0 = off)"));
    v.push_back(num_key("vt_min_patch_normalisation_std", &C::lv, &LocalViewParams::min_patch_std, 0, 1, false, "a number in [0, 1]"));
    // Pose cells (§3).
    v.push_back(int_key("pc_dim_xy", &C::pc, &PoseCellParams::dim_xy, 3, 1024, "an integer in [3, 1024]"));
    v.push_back(int_key("pc_dim_th", &C::pc, &PoseCellParams::dim_th, 3, 1024, "an integer in [3, 1024]"));
    v.push_back(int_key("pc_w_e_dim", &C::pc, &PoseCellParams::w_e_dim, 1, 1023, "an odd integer >= 1"));
    v.push_back(int_key("pc_w_i_dim", &C::pc, &PoseCellParams::w_i_dim, 1, 1023, "an odd integer >= 1"));
    v.push_back(int_key("pc_w_e_var", &C::pc, &PoseCellParams::w_e_var, 1, 1024, "an integer standard deviation >= 1"));
    v.push_back(int_key("pc_w_i_var", &C::pc, &PoseCellParams::w_i_var, 1, 1024, "an integer standard deviation >= 1"));
    v.push_back(num_key("pc_global_inhib", &C::pc, &PoseCellParams::global_inhib, 0, 1, false, "a number in [0, 1)"));
    v.push_back(num_key("pc_vt_inject_energy", &C::pc, &PoseCellParams::vt_inject_energy, 0, 1e6, false, "a number >= 0"));
    v.push_back(num_key("vt_active_decay", &C::pc, &PoseCellParams::vt_active_decay, 0, 1e6, true, "a number > 0"));
    v.push_back(num_key("pc_vt_restore", &C::pc, &PoseCellParams::vt_restore, 0, 1e6, false, "a number >= 0"));
    v.push_back(num_key("pc_cell_x_size", &C::pc, &PoseCellParams::cell_x_size, 0, 1e9, true, "a cell size in metres > 0"));
    v.push_back(num_key("exp_delta_pc_threshold", &C::pc, &PoseCellParams::exp_delta_pc_threshold, 0, 1e6, true, "a number > 0"));
    // Experience map (§4).
    v.push_back(num_key("exp_correction", &C::em, &ExperienceMapParams::correction, 0, 1, true, "a number in (0, 1]"));
    v.push_back(int_key("exp_loops", &C::em, &ExperienceMapParams::loops, 0, 100000, "an integer >= 0"));
    v.push_back(num_key("exp_initial_em_deg", &C::em, &ExperienceMapParams::initial_em_deg, -360, 360, false, "degrees in [-360, 360]"));
    v.push_back(int_key("goal_every_frames", &C::em, &ExperienceMapParams::goal_every_frames, 0, big * 1024, "an integer >= 0 (0 = no goals)"));
    // Odometry source and visual odometry (§5).
    v.push_back({"odometry_source",
                 [](C& c, const JsonView& j) {
                   std::string s = j.get_string();
                   if (s != "dataset" && s != "vo") j.fail("\"dataset\" or \"vo\"");
                   c.use_visual_odometry = s == "vo";
                 },
                 [](const C& c) { return json(c.use_visual_odometry ? "vo" : "dataset"); }});
    v.push_back(int_key("vtrans_image_x_min", &C::vo, &VisualOdometryParams::trans_x_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("vtrans_image_x_max", &C::vo, &VisualOdometryParams::trans_x_max));
    v.push_back(int_key("vtrans_image_y_min", &C::vo, &VisualOdometryParams::trans_y_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("vtrans_image_y_max", &C::vo, &VisualOdometryParams::trans_y_max));
    v.push_back(int_key("vrot_image_x_min", &C::vo, &VisualOdometryParams::rot_x_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("vrot_image_x_max", &C::vo, &VisualOdometryParams::rot_x_max));
    v.push_back(int_key("vrot_image_y_min", &C::vo, &VisualOdometryParams::rot_y_min, 0, big, "a pixel index >= 0"));
    v.push_back(crop_max_key("vrot_image_y_max", &C::vo, &VisualOdometryParams::rot_y_max));
    v.push_back(num_key("camera_fov_deg", &C::vo, &VisualOdometryParams::camera_fov_deg, 0, 360, true, "degrees in (0, 360]"));
    v.push_back(num_key("camera_hz", &C::vo, &VisualOdometryParams::camera_hz, 0, 1e6, true, "a frame rate > 0"));
    v.push_back(num_key("vtrans_scaling", &C::vo, &VisualOdometryParams::trans_scaling, 0, 1e9, false, "a number >= 0"));
    v.push_back(num_key("vtrans_max", &C::vo, &VisualOdometryParams::trans_max, 0, 1e9, true, "a speed in m/s > 0"));
    // Nominal image size.
    v.push_back({"image_width", [](C& c, const JsonView& j) {
                   long long x = j.get_int();
                   if (x < 1 || x > big) j.fail("a width in pixels >= 1");
                   c.image_width = int(x);
                 }, [](const C& c) { return json(c.image_width); }});
    v.push_back({"image_height", [](C& c, const JsonView& j) {
                   long long x = j.get_int();
                   if (x < 1 || x > big) j.fail("a height in pixels >= 1");
                   c.image_height = int(x);
                 }, [](const C& c) { return json(c.image_height); }});
    return v;
  }();
  return k;
}

fs::path presets_dir() { return source_dir() / "algorithms" / "ratslam" / "presets"; }

// Relations between keys (impossible combinations), named by the key that breaks them.
void check_relations(const Config& c, const std::string& where) {
  auto key = [&](const std::string& k) { return where + ": " + k; };
  auto crop = [&](const char* kmin, int mn, const char* kmax, int mx) {
    if (mx != -1 && mx <= mn)
      throw InputError(key(kmax), std::to_string(mx), fmt::format("-1 or a value > {} = {}", kmin, mn));
  };
  crop("image_crop_x_min", c.lv.crop_x_min, "image_crop_x_max", c.lv.crop_x_max);
  crop("image_crop_y_min", c.lv.crop_y_min, "image_crop_y_max", c.lv.crop_y_max);
  if (c.pc.w_e_dim % 2 == 0) throw InputError(key("pc_w_e_dim"), std::to_string(c.pc.w_e_dim), "an odd kernel size");
  if (c.pc.w_i_dim % 2 == 0) throw InputError(key("pc_w_i_dim"), std::to_string(c.pc.w_i_dim), "an odd kernel size");
  int mind = std::min(c.pc.dim_xy, c.pc.dim_th);
  if (c.pc.w_e_dim > mind)
    throw InputError(key("pc_w_e_dim"), std::to_string(c.pc.w_e_dim), fmt::format("a kernel no larger than the pose-cell grid ({})", mind));
  if (c.pc.w_i_dim > mind)
    throw InputError(key("pc_w_i_dim"), std::to_string(c.pc.w_i_dim), fmt::format("a kernel no larger than the pose-cell grid ({})", mind));
  if (mind < 7) throw InputError(key(c.pc.dim_xy < c.pc.dim_th ? "pc_dim_xy" : "pc_dim_th"), std::to_string(mind),
                                 "at least 7 cells (the packet centre averages a 7-cell box, §3.4.7)");
  if (!c.lv.panoramic && 2 * c.lv.shift_match >= c.lv.template_x)
    throw InputError(key("vt_shift_match"), std::to_string(c.lv.shift_match),
                     fmt::format("2 * vt_shift_match < template_x_size ({}) in non-panoramic mode", c.lv.template_x));
  if (c.lv.panoramic && c.lv.step_match >= c.lv.template_x)
    throw InputError(key("vt_step_match"), std::to_string(c.lv.step_match), "a step smaller than template_x_size");
  if (c.lv.patch_normalise > 0 && 2 * c.lv.patch_normalise + 1 > std::max(c.lv.template_x, c.lv.template_y))
    throw InputError(key("vt_patch_normalise"), std::to_string(c.lv.patch_normalise), "a patch no larger than the template");
  // Explicit crops that do not divide into template blocks drop pixels (§8.17).
  if (c.lv.crop_x_max != -1 && (c.lv.crop_x_max - c.lv.crop_x_min) % c.lv.template_x != 0)
    warn_once("image_crop_x_max", fmt::format("{}: crop width {} is not a multiple of template_x_size {}: the last {} columns are ignored{}",
                                              where, c.lv.crop_x_max - c.lv.crop_x_min, c.lv.template_x,
                                              (c.lv.crop_x_max - c.lv.crop_x_min) % c.lv.template_x,
                                              c.lv.panoramic ? " (this breaks the 360 degree wrap)" : ""));
  if (c.lv.crop_y_max != -1 && (c.lv.crop_y_max - c.lv.crop_y_min) % c.lv.template_y != 0)
    warn_once("image_crop_y_max", fmt::format("{}: crop height {} is not a multiple of template_y_size {}: the last {} rows are ignored",
                                              where, c.lv.crop_y_max - c.lv.crop_y_min, c.lv.template_y,
                                              (c.lv.crop_y_max - c.lv.crop_y_min) % c.lv.template_y));
  if (c.use_visual_odometry) {
    crop("vtrans_image_x_min", c.vo.trans_x_min, "vtrans_image_x_max", c.vo.trans_x_max);
    crop("vtrans_image_y_min", c.vo.trans_y_min, "vtrans_image_y_max", c.vo.trans_y_max);
    crop("vrot_image_x_min", c.vo.rot_x_min, "vrot_image_x_max", c.vo.rot_x_max);
    crop("vrot_image_y_min", c.vo.rot_y_min, "vrot_image_y_max", c.vo.rot_y_max);
  }
}

}  // namespace

void warn_once(const std::string& key, const std::string& message) {
  static std::mutex mu;
  static std::set<std::string> said;
  std::lock_guard lk(mu);
  if (!said.insert(key).second) return;
  std::fprintf(stderr, "adequa: warning: %s\n", message.c_str());
}

std::vector<std::string> preset_names() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(presets_dir(), ec))
    if (e.path().extension() == ".json") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

Config config_from_json(const json& j, const std::string& where) {
  JsonView root(j, where);
  root.require_format(kFormat);
  std::set<std::string> allowed = {"format", "name", "description"};
  for (const auto& k : keys()) allowed.insert(k.name);
  root.allow_only(allowed);
  Config c;
  c.source = where;
  c.name = root.string_or("name", fs::path(where).stem().string());
  c.description = root.string_or("description", "");
  for (const auto& k : keys()) k.read(c, root.at(k.name));  // every key required
  check_relations(c, where);
  return c;
}

json config_to_json(const Config& c) {
  json j = json::object();
  j["format"] = kFormat;
  j["name"] = c.name;
  if (!c.description.empty()) j["description"] = c.description;
  for (const auto& k : keys()) j[k.name] = k.write(c);
  return j;
}

Config load_config(const std::string& preset, const std::string& compat, const json& overrides) {
  std::string name = preset.empty() ? "new_college" : preset;
  fs::path path;
  if (name.find('/') != std::string::npos || name.ends_with(".json")) {
    path = name;
    if (!fs::exists(path)) throw InputError("--preset", "\"" + name + "\" (no such file)", "a preset name or a JSON file");
  } else {
    path = presets_dir() / (name + ".json");
    if (!fs::exists(path)) {
      std::string names;
      for (const auto& n : preset_names()) names += (names.empty() ? "" : ", ") + n;
      throw InputError("--preset", "\"" + name + "\"", "a preset JSON file or one of: " + names);
    }
  }
  json j = load_json_file(path);
  std::string where = path.string();
  if (!overrides.is_null() && !overrides.empty()) {
    if (!overrides.is_object()) throw InputError("algorithm options", describe(overrides), "an object of preset keys");
    if (!j.is_object()) throw InputError(where, describe(j), "an object");
    for (auto it = overrides.begin(); it != overrides.end(); ++it) {
      if (!j.contains(it.key()))
        throw InputError("algorithm options: " + it.key(), "unknown key \"" + it.key() + "\"", "a key of preset " + where);
      j[it.key()] = it.value();
    }
    where += " (with overrides)";
  }
  Config c = config_from_json(j, where);
  if (compat == "openratslam") c.behaviour.compat = true;
  else if (!compat.empty()) throw InputError("--compat", "\"" + compat + "\"", "\"openratslam\" or nothing");
  return c;
}

void check_image_size(const Config& c, int width, int height, const std::string& where) {
  auto axis = [&](const char* kmin, int mn, const char* kmax, int mx, int size, int tsize, const char* tkey) {
    int hi = mx == -1 ? size : mx;
    if (mx > size)
      throw InputError(c.source + ": " + kmax, std::to_string(mx), fmt::format("at most the image size {} of {}", size, where));
    if (mn >= hi)
      throw InputError(c.source + ": " + kmin, std::to_string(mn), fmt::format("less than the crop end {} ({})", hi, where));
    if (tsize > 0) {
      if ((hi - mn) < tsize)
        throw InputError(c.source + ": " + tkey, std::to_string(tsize), fmt::format("at most the crop size {} ({})", hi - mn, where));
      if (mx == -1 && (hi - mn) % tsize != 0)
        warn_once(kmax, fmt::format("{}: crop size {} of {} is not a multiple of {} {}: {} pixels are ignored", c.source, hi - mn,
                                    where, tkey, tsize, (hi - mn) % tsize));
    }
  };
  axis("image_crop_x_min", c.lv.crop_x_min, "image_crop_x_max", c.lv.crop_x_max, width, c.lv.template_x, "template_x_size");
  axis("image_crop_y_min", c.lv.crop_y_min, "image_crop_y_max", c.lv.crop_y_max, height, c.lv.template_y, "template_y_size");
  if (c.use_visual_odometry) {
    axis("vtrans_image_x_min", c.vo.trans_x_min, "vtrans_image_x_max", c.vo.trans_x_max, width, 0, "");
    axis("vtrans_image_y_min", c.vo.trans_y_min, "vtrans_image_y_max", c.vo.trans_y_max, height, 0, "");
    axis("vrot_image_x_min", c.vo.rot_x_min, "vrot_image_x_max", c.vo.rot_x_max, width, 0, "");
    axis("vrot_image_y_min", c.vo.rot_y_min, "vrot_image_y_max", c.vo.rot_y_max, height, 0, "");
    auto wide = [&](const char* k, int mn, int mx) {
      int w = (mx == -1 ? width : mx) - mn;
      if (w <= VisualOdometryParams::kSearch)
        throw InputError(c.source + ": " + k, std::to_string(mx),
                         fmt::format("a crop wider than the {} px search range (width {} of {})", VisualOdometryParams::kSearch, w, where));
    };
    wide("vtrans_image_x_max", c.vo.trans_x_min, c.vo.trans_x_max);
    wide("vrot_image_x_max", c.vo.rot_x_min, c.vo.rot_x_max);
  }
}

}  // namespace adequa::ratslam
