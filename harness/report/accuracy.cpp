#include "harness/report/accuracy.hpp"

#include <cmath>

#include <fmt/format.h>

namespace adequa::report {

json metric_at(const json& summary, const std::string& path) {
  const json* j = &summary;
  std::size_t p = 0;
  while (p <= path.size()) {
    std::size_t e = path.find('.', p);
    const std::string key = path.substr(p, e == std::string::npos ? std::string::npos : e - p);
    if (!j->is_object() || !j->contains(key)) return nullptr;
    j = &(*j)[key];
    if (e == std::string::npos) break;
    p = e + 1;
  }
  return j->is_number() ? *j : json(nullptr);
}

namespace {
std::string num(double v) {
  if (v == std::round(v) && std::fabs(v) < 1e9) return fmt::format("{:.0f}", v);
  return fmt::format("{:.4g}", v);
}
}  // namespace

AccuracyCheck check_accuracy(const json& summary, const Study& st) {
  AccuracyCheck c;
  if (st.accuracy.empty() || !summary.is_object() || summary.empty()) return c;
  c.checked = true;
  for (const AccuracyGate& g : st.accuracy) {
    const json v = metric_at(summary, g.metric);
    c.labels.push_back(g.label);
    c.values.push_back(v);
    if (v.is_null()) {
      if (g.required) c.failures.push_back(fmt::format("{} missing from summary.json ({})", g.label, g.metric));
      continue;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x)) {
      c.failures.push_back(fmt::format("{} = {} (not finite)", g.label, x));
      continue;
    }
    if (g.max && x > *g.max) c.failures.push_back(fmt::format("{} = {} > {}", g.label, num(x), num(*g.max)));
    if (!g.max_of.empty()) {
      const json lim = metric_at(summary, g.max_of);
      if (lim.is_null()) c.failures.push_back(fmt::format("{}: {} missing from summary.json", g.label, g.max_of));
      else if (const double bound = g.factor * lim.get<double>() + g.slack; x > bound)
        c.failures.push_back(fmt::format("{} = {} > {}{}{} = {}", g.label, num(x), g.factor == 1 ? "" : num(g.factor) + " × ", g.max_of,
                                         g.slack == 0 ? "" : " + " + num(g.slack), num(bound)));
    }
  }
  c.valid = c.failures.empty();
  return c;
}

std::string AccuracyCheck::text() const {
  if (!checked) return "no accuracy recorded";
  std::string s;
  for (std::size_t i = 0; i < labels.size(); ++i)
    s += (i ? ", " : "") + labels[i] + " " + (values[i].is_null() ? std::string("—") : num(values[i].get<double>()));
  if (!valid) {
    s += " — **INVALID**: ";
    for (std::size_t i = 0; i < failures.size(); ++i) s += (i ? "; " : "") + failures[i];
  }
  return s;
}

json AccuracyCheck::to_json() const {
  json j = {{"checked", checked}, {"valid", valid}, {"failures", failures}, {"metrics", json::object()}};
  for (std::size_t i = 0; i < labels.size(); ++i) j["metrics"][labels[i]] = values[i];
  return j;
}

RunFolder read_study_folder(const std::filesystem::path& dir, const std::string& mode, const std::filesystem::path& root, const Study& st,
                            AccuracyCheck* check) {
  RunFolder f = read_run_folder(dir, mode, root);
  AccuracyCheck c;
  if (f.usable()) c = check_accuracy(f.summary, st);
  if (c.checked && !c.valid) {
    f.status = "INVALID";
    f.reason = "accuracy gate broken: ";
    for (std::size_t i = 0; i < c.failures.size(); ++i) f.reason += (i ? "; " : "") + c.failures[i];
    f.complete_runs.clear();
    f.rows.clear();
  }
  if (check) *check = c;
  return f;
}

std::vector<std::string> accuracy_disagreements(const std::map<std::string, AccuracyCheck>& by_mode, const Study& st) {
  std::vector<std::string> notes;
  const AccuracyCheck* ref = nullptr;
  std::string ref_mode;
  auto it = by_mode.find("cpu");
  if (it != by_mode.end() && it->second.checked) ref = &it->second, ref_mode = "cpu";
  for (const auto& [m, c] : by_mode)
    if (!ref && c.checked) ref = &c, ref_mode = m;
  if (!ref) return notes;
  for (const auto& [m, c] : by_mode) {
    if (m == ref_mode || !c.checked) continue;
    for (std::size_t i = 0; i < c.values.size() && i < ref->values.size(); ++i) {
      if (c.values[i].is_null() || ref->values[i].is_null()) continue;
      const double a = c.values[i].get<double>(), b = ref->values[i].get<double>();
      if (std::fabs(a - b) > st.accuracy_agree_abs + st.accuracy_agree_rel * std::fabs(b))
        notes.push_back(fmt::format("{}: {} is {} under the {} mapping and {} under {}; the mappings run the same algorithm, so they should "
                                    "agree within {:g} %",
                                    st.id, c.labels[i], num(a), m, num(b), ref_mode, st.accuracy_agree_rel * 100));
    }
  }
  return notes;
}

}  // namespace adequa::report
