#include "partitioner/callgrind/writer.hpp"

namespace adequa::callgrind {

namespace {
void costs(std::string& s, const Costs& c) {
  s += "0";
  for (auto x : c) s += " " + std::to_string(x);
  s += "\n";
}
// Names run to the end of the line; an empty one is written as callgrind writes unknowns.
std::string name_or_unknown(const std::string& n) { return n.empty() ? "???" : n; }
}  // namespace

std::string to_callgrind_text(const CostTable& t, const std::string& cmd, const std::string& trigger) {
  std::string s = "# callgrind format\nversion: 1\ncreator: adequa (function-level sum of callgrind parts)\n";
  if (!cmd.empty()) s += "cmd: " + cmd + "\n";
  s += "part: 1\n";
  if (!trigger.empty()) s += "desc: Trigger: " + trigger + "\n";
  s += "positions: line\nevents:";
  for (const auto& e : t.events) s += " " + e;
  s += "\n\n";
  std::vector<std::vector<const CallEdge*>> out(t.functions.size());
  for (const CallEdge& e : t.edges)
    if (e.caller != e.callee) out[e.caller].push_back(&e);
  for (std::size_t f = 0; f < t.functions.size(); ++f) {
    const Function& fn = t.functions[f];
    if (!fn.object.empty()) s += "ob=" + fn.object + "\n";
    s += "fl=" + name_or_unknown(fn.file) + "\nfn=" + fn.name + "\n";
    costs(s, fn.self);
    for (const CallEdge* e : out[f]) {
      const Function& callee = t.functions[e->callee];
      if (!callee.object.empty()) s += "cob=" + callee.object + "\n";
      s += "cfi=" + name_or_unknown(callee.file) + "\ncfn=" + callee.name + "\ncalls=" + std::to_string(e->count) + " 0\n";
      costs(s, e->inclusive);
    }
    s += "\n";
  }
  s += "totals:";
  for (auto x : t.self_total()) s += " " + std::to_string(x);
  s += "\n";
  return s;
}

}  // namespace adequa::callgrind
