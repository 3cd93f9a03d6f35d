#include "harness/report/tables.hpp"

#include <cmath>

#include <fmt/format.h>

#include "harness/util/stats.hpp"

namespace adequa::report {

std::string fmt_ms(double v) {
  if (std::isnan(v)) return "n/a";
  double a = std::fabs(v);
  if (a >= 100) return fmt::format("{:.1f}", v);
  if (a >= 1) return fmt::format("{:.2f}", v);
  if (a >= 0.01) return fmt::format("{:.3f}", v);
  return fmt::format("{:.4f}", v);
}

json AccelCell::to_json() const {
  if (!available) return {{"available", false}, {"why", why}};
  return {{"available", true},
          {"pct", pct},
          {"formula", "(1 - t_of / t_vs) * 100 of the two cells' means"},
          {"welch_p", std::isnan(p) ? json(nullptr) : json(p)},
          {"verdict", verdict},
          {"test", "Welch's t test over the two cells' run means, two-sided, alpha 0.05"}};
}

namespace {

std::optional<double> paper_time(const Profile* paper, const std::string& block, const std::string& kind) {
  if (!paper || block.empty() || kind.empty()) return std::nullopt;
  auto it = paper->blocks.find(block);
  if (it == paper->blocks.end()) return std::nullopt;
  auto k = it->second.time_ms.find(kind);
  if (k == it->second.time_ms.end()) return std::nullopt;
  return k->second.mean;
}

int column_of(const TableSpec& s, const std::string& mode) {
  for (std::size_t i = 0; i < s.columns.size(); ++i)
    if (s.columns[i].mode == mode) return int(i);
  return -1;
}

void fill_accels(const TableSpec& spec, const Profile* paper, BuiltRow& r) {
  for (const auto& a : spec.accels) {
    int io = column_of(spec, a.of), iv = column_of(spec, a.vs);
    AccelCell c;
    const Cell &co = r.ours[io], &cv = r.ours[iv];
    if (co.available && cv.available) {
      c.available = true;
      c.pct = acceleration_pct(co.mean, cv.mean);
      const WelchTest w = welch_t_test(co.per_run, cv.per_run);
      c.p = w.p;
      c.verdict = compare_times(w);
    } else {
      c.why = !co.available ? co.why : cv.why;
    }
    r.ours_acc.push_back(c);
    std::optional<double> pa;
    if (r.paper[io] && r.paper[iv] && *r.paper[iv] > 0) pa = acceleration_pct(*r.paper[io], *r.paper[iv]);
    r.paper_acc.push_back(pa);
    std::optional<double> pr;
    if (!r.is_total && !r.spec.paper_block.empty()) {
      if (a.printed_from_profile && paper) {
        auto it = paper->blocks.find(r.spec.paper_block);
        if (it != paper->blocks.end() && it->second.extra.contains("acceleration_pct_printed"))
          pr = it->second.extra["acceleration_pct_printed"].get<double>();
      } else if (auto it = a.printed.find(r.spec.paper_block); it != a.printed.end()) {
        pr = it->second;
      }
    }
    r.printed_acc.push_back(pr);
    // A printed value off by more than the rounding of a two-decimal print (0.005) plus the
    // rounding of the printed times themselves is a disagreement.
    const double tol = pr && *pr == std::round(*pr) ? 0.5 : 0.02;  // printed as an integer ("25") or with two decimals
    r.disagrees.push_back(pr && pa && std::fabs(*pr - *pa) > tol);
  }
}

void add_notes(BuiltTable& t) {
  for (const auto& r : t.rows)
    for (std::size_t k = 0; k < r.disagrees.size(); ++k)
      if (r.disagrees[k])
        t.notes.push_back(fmt::format("{} {}: the paper prints {:.2f} % for \"{}\"; its own times give {:.2f} %.", t.spec.id, r.spec.label,
                                      *r.printed_acc[k], t.spec.accels[k].label, *r.paper_acc[k]));
  // Identical rows in the paper (Table VII's Mapping and Loop detection) are kept as printed.
  for (std::size_t i = 0; i < t.rows.size(); ++i)
    for (std::size_t j = i + 1; j < t.rows.size(); ++j) {
      const auto &a = t.rows[i], &b = t.rows[j];
      if (a.is_total || b.is_total || a.spec.paper_block.empty() || b.spec.paper_block.empty()) continue;
      bool same = true, any = false;
      for (std::size_t c = 0; c < a.paper.size(); ++c) {
        if (a.paper[c].has_value() != b.paper[c].has_value() || (a.paper[c] && *a.paper[c] != *b.paper[c])) same = false;
        any |= a.paper[c].has_value();
      }
      if (same && any)
        t.notes.push_back(fmt::format("{}: the paper's rows \"{}\" and \"{}\" are identical in every column (kept as printed; "
                                      "probably a copy error in the paper).",
                                      t.spec.id, a.spec.label, b.spec.label));
    }
}

BuiltRow total_row(const BuiltTable& t, const std::map<std::string, RunFolder>& folders) {
  BuiltRow tot;
  tot.is_total = true;
  tot.spec.label = "total";
  for (const auto& r : t.rows) tot.spec.blocks.insert(tot.spec.blocks.end(), r.spec.blocks.begin(), r.spec.blocks.end());
  for (std::size_t c = 0; c < t.spec.columns.size(); ++c) {
    if (t.has_ours) {
      auto it = folders.find(t.spec.columns[c].mode);
      tot.ours.push_back(it == folders.end() ? Cell{} : block_time_cell(it->second, tot.spec.blocks));
      if (it == folders.end()) tot.ours.back().why = "not run";
    } else {
      tot.ours.push_back(Cell{});
    }
    std::optional<double> s;
    for (const auto& r : t.rows)
      if (r.paper[c]) s = s.value_or(0) + *r.paper[c];
    tot.paper.push_back(s);
  }
  return tot;
}

BuiltTable build(const TableSpec& spec, const std::map<std::string, RunFolder>* folders, const Profile* paper) {
  BuiltTable t;
  t.spec = spec;
  t.has_ours = folders != nullptr;
  t.has_paper = paper != nullptr;
  static const std::map<std::string, RunFolder> none;
  const auto& fo = folders ? *folders : none;
  for (const auto& c : spec.columns) {
    auto it = fo.find(c.mode);
    std::string st;
    if (t.has_ours) {
      if (it == fo.end()) st = "not run";
      else if (it->second.status != "complete") st = it->second.status + (it->second.reason.empty() ? "" : ": " + it->second.reason);
    }
    t.column_status.push_back(st);
  }
  for (const auto& rs : spec.rows) {
    BuiltRow r;
    r.spec = rs;
    for (const auto& c : spec.columns) {
      if (t.has_ours) {
        auto it = fo.find(c.mode);
        if (it == fo.end()) {
          Cell x;
          x.why = "not run";
          r.ours.push_back(x);
        } else {
          r.ours.push_back(block_time_cell(it->second, rs.blocks));
        }
      } else {
        r.ours.push_back(Cell{});
      }
      r.paper.push_back(paper_time(paper, rs.paper_block, c.paper_kind));
    }
    fill_accels(spec, paper, r);
    t.rows.push_back(std::move(r));
  }
  BuiltRow tot = total_row(t, fo);
  fill_accels(spec, paper, tot);
  t.rows.push_back(std::move(tot));
  add_notes(t);
  return t;
}

std::string ours_text(const Cell& c) {
  if (!c.available) return "—";
  if (std::isnan(c.ci95)) return fmt::format("{} (n={})", fmt_ms(c.mean), c.n_runs);
  return fmt::format("{} ± {} (n={})", fmt_ms(c.mean), fmt_ms(c.ci95), c.n_runs);
}
std::string opt_text(const std::optional<double>& v, const char* suffix = "") {
  return v ? fmt_ms(*v) + suffix : std::string("—");
}
std::string verdict_short(const AccelCell& a) {
  if (a.verdict == "no significant difference") return "n.s.";
  if (a.verdict == "too few runs to test") return "untested";
  return fmt::format("{}, p={}", a.verdict, a.p < 1e-4 ? std::string("<1e-4") : fmt::format("{:.2g}", a.p));
}
std::string pct_text(const AccelCell& a) { return a.available ? fmt::format("{:.2f} ({})", a.pct, verdict_short(a)) : "—"; }
std::string paper_pct_text(const BuiltRow& r, std::size_t k) {
  if (!r.paper_acc[k]) return "—";
  std::string s = fmt::format("{:.2f}", *r.paper_acc[k]);
  if (r.printed_acc[k]) s += fmt::format(" (printed {:.2f}{})", *r.printed_acc[k], r.disagrees[k] ? " ⚠" : "");
  return s;
}

std::string latex_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '%' || c == '&' || c == '_' || c == '#' || c == '$') o += '\\';
    o += c;
  }
  return o;
}

}  // namespace

BuiltTable build_table(const TableSpec& spec, const std::map<std::string, RunFolder>& folders, const Profile* paper) {
  return build(spec, &folders, paper);
}
BuiltTable build_paper_table(const TableSpec& spec, const Profile& paper) { return build(spec, nullptr, &paper); }

std::string table_markdown(const BuiltTable& t) {
  const auto& s = t.spec;
  std::string head = "| group | block |", sep = "|---|---|";
  for (const auto& c : s.columns) {
    if (!t.has_ours && c.paper_kind.empty()) continue;  // paper-only: no empty columns
    if (t.has_ours) {
      head += " " + c.label + " (ours, ms) |";
      sep += "---:|";
    }
    if (t.has_paper) {
      head += " " + c.label + " (paper, ms) |";
      sep += "---:|";
    }
  }
  for (const auto& a : s.accels) {
    if (t.has_ours) {
      head += " " + a.label + " (ours) |";
      sep += "---:|";
    }
    if (t.has_paper) {
      head += " " + a.label + " (paper) |";
      sep += "---:|";
    }
  }
  std::string out = head + "\n" + sep + "\n";
  for (const auto& r : t.rows) {
    std::string line = r.is_total ? "| **total** | |" : "| " + r.spec.group + " | " + r.spec.label + (r.spec.paper_block.empty() ? " (not in the paper)" : "") + " |";
    for (std::size_t c = 0; c < s.columns.size(); ++c) {
      if (!t.has_ours && s.columns[c].paper_kind.empty()) continue;
      if (t.has_ours) line += " " + ours_text(r.ours[c]) + " |";
      if (t.has_paper) line += " " + opt_text(r.paper[c]) + " |";
    }
    for (std::size_t k = 0; k < s.accels.size(); ++k) {
      if (t.has_ours) line += " " + pct_text(r.ours_acc[k]) + " |";
      if (t.has_paper) line += " " + paper_pct_text(r, k) + " |";
    }
    out += line + "\n";
  }
  out += "\n";
  if (t.has_ours) {
    out += "Ours: mean over complete runs of each run's mean ms per frame ± the half-width of its 95 % confidence interval (Student's t "
           "over the run means), n = runs (std and p5–p95 over frames in the CSV); acceleration % = (1 − t_of / t_vs) × 100 of the means, "
           "with Welch's t test of the two columns' run means (two-sided, α = 0.05): faster / slower with its p, n.s. = no significant difference.";
    if (t.has_paper) out += " Paper values: " + s.paper_platform + " (" + s.paper_profile + "); its percentages recomputed from its times, the printed value in brackets (⚠ where they differ by more than the rounding of the print allows).";
    out += "\n";
    for (std::size_t c = 0; c < s.columns.size(); ++c)
      if (!t.column_status[c].empty()) out += "\n- " + s.columns[c].label + " (ours): " + t.column_status[c] + ".";
  } else {
    out += "The paper's values (" + s.paper_platform + ", " + s.paper_profile + "); every percentage recomputed from the times, the printed value in brackets (⚠ where they differ by more than the rounding of the print allows).";
  }
  for (const auto& n : t.notes) out += "\n- " + n;
  if (!s.note.empty()) out += "\n- " + s.note;
  out += "\n";
  return out;
}

std::string table_csv(const BuiltTable& t) {
  std::string out = "table,row,group,column,ours_mean_ms,ours_std_ms,ours_p5_ms,ours_p95_ms,n_runs,frames,paper_ms,ours_status,source_records,source_runs,ours_ci95_ms,welch_p,verdict\n";
  auto q = [](const std::string& s) { return "\"" + s + "\""; };
  for (const auto& r : t.rows) {
    for (std::size_t c = 0; c < t.spec.columns.size(); ++c) {
      const Cell& x = r.ours[c];
      std::string runs;
      if (x.available)
        for (const auto& v : x.source["runs"]) runs += (runs.empty() ? "" : " ") + std::to_string(v.get<int>());
      out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", q(t.spec.id), q(r.spec.label), q(r.spec.group), q(t.spec.columns[c].label),
                         x.available ? fmt::format("{:.6f}", x.mean) : "", x.available ? fmt::format("{:.6f}", x.std) : "",
                         x.available ? fmt::format("{:.6f}", x.p5) : "", x.available ? fmt::format("{:.6f}", x.p95) : "",
                         x.available ? std::to_string(x.n_runs) : "", x.available ? std::to_string(x.frames) : "",
                         r.paper[c] ? fmt::format("{}", *r.paper[c]) : "", q(x.available ? "measured" : x.why),
                         x.available ? q(x.source["records"].get<std::string>()) : "", q(runs),
                         x.available && !std::isnan(x.ci95) ? fmt::format("{:.6f}", x.ci95) : "", "", "");
    }
    for (std::size_t k = 0; k < t.spec.accels.size(); ++k) {
      const auto& a = r.ours_acc[k];
      out += fmt::format("{},{},{},{},{},,,,,,{},{},,,,{},{}\n", q(t.spec.id), q(r.spec.label), q(r.spec.group),
                         q(t.spec.accels[k].label + " (" + t.spec.accels[k].of + " vs " + t.spec.accels[k].vs + ")"),
                         a.available ? fmt::format("{:.4f}", a.pct) : "", r.paper_acc[k] ? fmt::format("{:.4f}", *r.paper_acc[k]) : "",
                         q(a.available ? "percent" : a.why), a.available && !std::isnan(a.p) ? fmt::format("{:.6g}", a.p) : "",
                         q(a.available ? a.verdict : ""));
    }
  }
  return out;
}

std::string table_latex(const BuiltTable& t) {
  const auto& s = t.spec;
  int ncol = 2 + int(s.columns.size() + s.accels.size()) * ((t.has_ours ? 1 : 0) + (t.has_paper ? 1 : 0));
  std::string out = "% " + s.id + " — " + s.title + " (generated by adequa reproduce)\n\\begin{table}[t]\n\\centering\n\\caption{" +
                    latex_escape(s.id + ": " + s.title) + "}\n\\begin{tabular}{ll" + std::string(std::size_t(ncol - 2), 'r') + "}\n\\hline\nGroup & Block";
  for (const auto& c : s.columns) {
    if (t.has_ours) out += " & " + latex_escape(c.label) + " (ours)";
    if (t.has_paper) out += " & " + latex_escape(c.label) + " (paper)";
  }
  for (const auto& a : s.accels) {
    if (t.has_ours) out += " & " + latex_escape(a.label) + " (ours)";
    if (t.has_paper) out += " & " + latex_escape(a.label) + " (paper)";
  }
  out += " \\\\\n\\hline\n";
  for (const auto& r : t.rows) {
    out += r.is_total ? "\\hline\nTotal & " : latex_escape(r.spec.group) + " & " + latex_escape(r.spec.label);
    for (std::size_t c = 0; c < s.columns.size(); ++c) {
      if (t.has_ours) {
        const Cell& x = r.ours[c];
        out += " & " + (x.available ? fmt::format("${} \\pm {}$", fmt_ms(x.mean), fmt_ms(x.std)) : std::string("--"));
      }
      if (t.has_paper) out += " & " + (r.paper[c] ? fmt_ms(*r.paper[c]) : std::string("--"));
    }
    for (std::size_t k = 0; k < s.accels.size(); ++k) {
      if (t.has_ours) out += " & " + (r.ours_acc[k].available ? fmt::format("{:.2f}", r.ours_acc[k].pct) : std::string("--"));
      if (t.has_paper) out += " & " + (r.paper_acc[k] ? fmt::format("{:.2f}", *r.paper_acc[k]) : std::string("--"));
    }
    out += " \\\\\n";
  }
  out += "\\hline\n\\end{tabular}\n\\end{table}\n";
  return out;
}

json table_json(const BuiltTable& t) {
  json j;
  j["format"] = "adequa.report-table/1";
  j["id"] = t.spec.id;
  j["title"] = t.spec.title;
  j["paper_profile"] = t.spec.paper_profile;
  j["paper_platform"] = t.spec.paper_platform;
  j["columns"] = json::array();
  for (std::size_t c = 0; c < t.spec.columns.size(); ++c)
    j["columns"].push_back({{"mode", t.spec.columns[c].mode}, {"label", t.spec.columns[c].label}, {"paper_kind", t.spec.columns[c].paper_kind},
                            {"status", t.column_status[c].empty() ? "measured" : t.column_status[c]}});
  j["accelerations"] = json::array();
  for (const auto& a : t.spec.accels) j["accelerations"].push_back({{"of", a.of}, {"vs", a.vs}, {"label", a.label}});
  j["rows"] = json::array();
  for (const auto& r : t.rows) {
    json row = {{"label", r.spec.label}, {"group", r.spec.group}, {"blocks", r.spec.blocks}, {"paper_block", r.spec.paper_block}, {"total", r.is_total}};
    row["cells"] = json::array();
    for (std::size_t c = 0; c < t.spec.columns.size(); ++c) {
      json cell = t.has_ours ? r.ours[c].to_json() : json::object();
      cell["column"] = t.spec.columns[c].mode;
      cell["paper_ms"] = r.paper[c] ? json(*r.paper[c]) : json(nullptr);
      row["cells"].push_back(cell);
    }
    row["accelerations"] = json::array();
    for (std::size_t k = 0; k < t.spec.accels.size(); ++k) {
      json a = t.has_ours ? r.ours_acc[k].to_json() : json::object();
      a["paper_recomputed_pct"] = r.paper_acc[k] ? json(*r.paper_acc[k]) : json(nullptr);
      a["paper_printed_pct"] = r.printed_acc[k] ? json(*r.printed_acc[k]) : json(nullptr);
      a["paper_disagrees"] = bool(r.disagrees[k]);
      row["accelerations"].push_back(a);
    }
    j["rows"].push_back(row);
  }
  j["notes"] = t.notes;
  return j;
}

}  // namespace adequa::report
