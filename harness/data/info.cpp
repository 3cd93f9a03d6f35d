#include "harness/data/info.hpp"

#include <fmt/format.h>

#include <cmath>

#include "harness/data/readers.hpp"

namespace adequa {

json dataset_info(const Dataset& ds) {
  json j = {{"format", "adequa.dataset_info/1"}, {"path", ds.path()}, {"kind", ds.kind()}, {"frames", ds.size()}};
  Frame f0 = ds.frame(0);
  j["image"] = {{"width", f0.left.cols}, {"height", f0.left.rows}, {"channels", f0.left.channels()}};
  j["stereo"] = !f0.right.empty();
  Frame fl = ds.size() > 1 ? ds.frame(ds.size() - 1) : f0;
  j["time"] = {{"first_s", f0.timestamp}, {"last_s", fl.timestamp},
               {"rate_hz", ds.size() > 1 && fl.timestamp > f0.timestamp ? (ds.size() - 1) / (fl.timestamp - f0.timestamp) : 0.0}};
  if (auto c = ds.calibration())
    j["calibration"] = {{"fx", c->fx}, {"fy", c->fy}, {"cx", c->cx}, {"cy", c->cy}, {"baseline_m", c->baseline}};
  j["odometry"] = ds.has_odometry();
  j["ground_truth"] = ds.has_ground_truth();
  // Ground-truth path length without decoding images where the reader has the table.
  double len = 0;
  bool have_len = false;
  if (auto* k = dynamic_cast<const KittiDataset*>(&ds); k && !k->poses().empty()) {
    for (std::size_t i = 1; i < k->poses().size(); ++i) len += (k->poses()[i].col(3) - k->poses()[i - 1].col(3)).norm();
    have_len = true;
    j["right_images"] = k->right_count();
  } else if (auto* p = dynamic_cast<const PanoramicDataset*>(&ds); p && !p->ground_truth().empty()) {
    const auto& g = p->ground_truth();
    for (std::size_t i = 1; i < g.size(); ++i) len += std::hypot(g[i].x - g[i - 1].x, g[i].y - g[i - 1].y);
    have_len = true;
  }
  if (have_len) j["ground_truth_path_m"] = len;
  json m = ds.meta();
  if (m.is_object() && m.contains("format")) {
    json r = json::object();
    for (const char* key : {"format", "kind", "seed", "laps", "frames", "speed_mps", "lap_length_m"})
      if (m.contains(key)) r[key] = m[key];
    if (m.contains("revisits") && m["revisits"].is_array()) r["revisit_frames"] = m["revisits"].size();
    if (m.contains("world") && m["world"].contains("route")) r["route"] = m["world"]["route"];
    if (m.contains("lighting")) r["lighting"] = m["lighting"];
    j["meta"] = r;
  }
  return j;
}

std::string format_dataset_info(const json& j) {
  std::string s = fmt::format("{}: {} dataset, {} frames, {}x{} {}\n", j["path"].get<std::string>(), j["kind"].get<std::string>(),
                              j["frames"].get<std::size_t>(), j["image"]["width"].get<int>(), j["image"]["height"].get<int>(),
                              j["stereo"].get<bool>() ? "stereo" : "mono");
  s += fmt::format("  time      {:.3f} .. {:.3f} s ({:.2f} Hz)\n", j["time"]["first_s"].get<double>(), j["time"]["last_s"].get<double>(),
                   j["time"]["rate_hz"].get<double>());
  if (j.contains("right_images")) s += fmt::format("  right     {} of {} frames have image_1\n", j["right_images"].get<std::size_t>(), j["frames"].get<std::size_t>());
  if (j.contains("calibration")) {
    const json& c = j["calibration"];
    s += fmt::format("  calib     fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f} baseline {:.4f} m\n", c["fx"].get<double>(), c["fy"].get<double>(),
                     c["cx"].get<double>(), c["cy"].get<double>(), c["baseline_m"].get<double>());
  }
  s += fmt::format("  odometry  {}\n", j["odometry"].get<bool>() ? "yes" : "no");
  s += fmt::format("  truth     {}", j["ground_truth"].get<bool>() ? "yes" : "no");
  if (j.contains("ground_truth_path_m")) s += fmt::format(" (path {:.1f} m)", j["ground_truth_path_m"].get<double>());
  s += "\n";
  if (j.contains("meta")) {
    const json& m = j["meta"];
    s += fmt::format("  rendered  seed {}, {} laps", m.value("seed", json(0)).dump(), m.value("laps", json(0)).dump());
    if (m.contains("route")) s += ", route " + m["route"].get<std::string>();
    if (m.contains("speed_mps")) s += fmt::format(", {:.2f} m/s", m["speed_mps"].get<double>());
    if (m.contains("revisit_frames")) s += fmt::format(", {} revisit frames", m["revisit_frames"].get<std::size_t>());
    s += "\n";
  }
  return s;
}

}  // namespace adequa
