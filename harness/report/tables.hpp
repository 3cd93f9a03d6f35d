#pragma once
// The paper's timing tables (IV–VII) in its layout — rows of blocks, columns of mappings,
// acceleration % columns — with our measured cells (mean ± std over runs, n) beside the paper's
// published values, each percentage recomputed from the times and the printed one flagged where
// it disagrees. Rendered as Markdown, CSV, LaTeX and a JSON sidecar that names the records every
// cell came from.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "harness/model/profile.hpp"
#include "harness/report/plan.hpp"
#include "harness/report/records.hpp"

namespace adequa::report {

struct AccelCell {
  bool available = false;
  std::string why;
  double pct = 0;
  // Welch's t test of the two cells' run means: p, and "faster" / "slower" / "no significant
  // difference" / "too few runs to test" for t_of against t_vs.
  double p = 0;
  std::string verdict;
  json to_json() const;
};

struct BuiltRow {
  TableRowSpec spec;
  bool is_total = false;
  std::vector<Cell> ours;                         // per column
  std::vector<std::optional<double>> paper;       // per column (ms)
  std::vector<AccelCell> ours_acc;                // per acceleration column
  std::vector<std::optional<double>> paper_acc;   // recomputed from the paper's times
  std::vector<std::optional<double>> printed_acc; // as printed in the paper
  std::vector<bool> disagrees;                    // |printed − recomputed| > 0.05 points
};

struct BuiltTable {
  TableSpec spec;
  std::vector<BuiltRow> rows;  // the spec's rows, then the total
  std::vector<std::string> column_status;  // per column: "" or why ours is missing ("not available: ...")
  std::vector<std::string> notes;          // flagged disagreements, duplicated rows
  bool has_ours = true;                    // false for `--paper`
  bool has_paper = false;
};

// Our figures from the mapping folders (mode -> folder), the paper's from `paper` (may be null).
BuiltTable build_table(const TableSpec& spec, const std::map<std::string, RunFolder>& folders, const Profile* paper);
// The paper's table alone (reproduce --paper).
BuiltTable build_paper_table(const TableSpec& spec, const Profile& paper);

std::string table_markdown(const BuiltTable& t);
std::string table_csv(const BuiltTable& t);
std::string table_latex(const BuiltTable& t);
json table_json(const BuiltTable& t);  // "adequa.report-table/1": every cell with its source

// "12.345" with a precision that suits the magnitude.
std::string fmt_ms(double v);

}  // namespace adequa::report
