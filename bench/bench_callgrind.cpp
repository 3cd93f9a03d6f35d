// Callgrind parser throughput and memory (issue 6: >= 100 MB/s; memory proportional to the number
// of distinct functions, not to the file size). The input is generated in the shape valgrind
// 3.19 writes with --cache-sim=yes --dump-instr=yes --combine-dumps=yes: compressed names
// defined once per part, relative subpositions, call lines, many parts.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "partitioner/callgrind/parser.hpp"

namespace fs = std::filesystem;
namespace cg = adequa::callgrind;

namespace {

// `parts` parts, each touching all `functions` functions with `lines` cost lines per function.
fs::path generate(int parts, int functions, int lines) {
  fs::path p = fs::temp_directory_path() / ("adequa-bench-callgrind-" + std::to_string(::getpid()) + "-" + std::to_string(parts) + ".out");
  if (fs::exists(p)) return p;
  std::ofstream out(p);
  std::mt19937_64 rng(7);
  out << "# callgrind format\nversion: 1\ncreator: callgrind-3.19.0\npid: 1\ncmd:  ./bench\n";
  std::string buf;
  for (int part = 1; part <= parts; ++part) {
    buf.clear();
    buf += "part: " + std::to_string(part) + "\n\ndesc: I1 cache: 32768 B, 64 B, 8-way associative\ndesc: Trigger: Client Request: block:FB" +
           std::to_string(part % 5 + 1) + "\n\npositions: instr line\nevents: Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw\n\n";
    std::uint64_t tot[9] = {0};
    for (int f = 0; f < functions; ++f) {
      buf += "ob=(" + std::to_string(f % 7 + 1) + ") /usr/lib/libobject" + std::to_string(f % 7) + ".so\n";
      buf += "fl=(" + std::to_string(f % 50 + 1) + ") /src/project/module" + std::to_string(f % 50) + ".cpp\n";
      buf += "fn=(" + std::to_string(f + 1) + ") ns::Class" + std::to_string(f) + "::method(std::vector<float, std::allocator<float> > const&, int)\n";
      buf += "0x" + std::to_string(400000 + f * 100) + " " + std::to_string(10 + f % 90);
      for (int l = 0; l < lines; ++l) {
        std::uint64_t c[9] = {rng() % 5000, rng() % 1500, rng() % 700, rng() % 3, rng() % 40, rng() % 20, 0, rng() % 5, rng() % 2};
        int n = (l % 4 == 0) ? 9 : 3;  // many lines have no miss columns
        buf += l == 0 ? "" : "+" + std::to_string(1 + l % 9) + " " + (l % 3 ? "*" : "+1");
        for (int e = 0; e < n; ++e) {
          buf += " " + std::to_string(c[e]);
          tot[e] += c[e];
        }
        buf += "\n";
        if (l % 16 == 15 && f + 1 < functions) {  // a call
          buf += "cfn=(" + std::to_string(f + 2) + ") ns::Class" + std::to_string(f + 1) + "::method(std::vector<float, std::allocator<float> > const&, int)\ncalls=" + std::to_string(1 + l % 5) + " 0x" + std::to_string(400000 + (f + 1) * 100) + " *\n* " +
                 std::to_string(rng() % 100000) + " " + std::to_string(rng() % 30000) + " " + std::to_string(rng() % 10000) + "\n";
        }
      }
      buf += "\n";
    }
    buf += "totals:";
    for (auto t : tot) buf += " " + std::to_string(t);
    buf += "\n\n";
    out << buf;
  }
  return p;
}

long max_rss_kib() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

void BM_ParseCallgrind(benchmark::State& state) {
  const int parts = int(state.range(0));
  fs::path p = generate(parts, 400, 64);
  const auto bytes = fs::file_size(p);
  std::size_t functions = 0, n_parts = 0;
  const long rss0 = max_rss_kib();
  for (auto _ : state) {
    cg::CostTable all;
    n_parts = 0;
    cg::parse_file(p, [&](cg::Part&& part) {
      all.merge(part.table);
      ++n_parts;
    });
    functions = all.functions.size();
    benchmark::DoNotOptimize(all);
  }
  state.SetBytesProcessed(std::int64_t(bytes) * state.iterations());
  state.counters["file_MB"] = double(bytes) / 1e6;
  state.counters["parts"] = double(n_parts);
  state.counters["functions"] = double(functions);
  state.counters["max_rss_growth_MiB"] = double(max_rss_kib() - rss0) / 1024.0;
  state.counters["max_rss_MiB"] = double(max_rss_kib()) / 1024.0;
}
// 25 parts ~ 20 MB, 100 parts ~ 81 MB: the same functions, 4x the text.
BENCHMARK(BM_ParseCallgrind)->Arg(25)->Arg(100)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  for (int parts : {25, 100}) {
    std::error_code ec;
    fs::remove(fs::temp_directory_path() / ("adequa-bench-callgrind-" + std::to_string(::getpid()) + "-" + std::to_string(parts) + ".out"), ec);
  }
  return 0;
}
