#pragma once
// Sources of the fixture programs (tiny: valgrind runs them ~50x slower).
#include <map>
#include <string>

namespace adequa::callgrind::testing {

// main -> region() -> {fib(10), blockB(500)}: the hand-checked call tree with recursion.
inline const std::map<std::string, std::string> kRecursion = {{"recursion.cpp", R"(
#include <cstdio>
__attribute__((noinline)) int fib(int n) { return n < 2 ? n : fib(n - 1) + fib(n - 2); }
__attribute__((noinline)) int blockB(int k) { int s = 0; for (int i = 0; i < k; ++i) s += i * (i ^ 3); return s; }
__attribute__((noinline)) int region() { return fib(10) + blockB(500); }
int main() { std::printf("%d\n", region()); return 0; }
)"}};

// Three worker threads doing identical work (run with --separate-threads=yes).
inline const std::map<std::string, std::string> kThreads = {{"threads.cpp", R"(
#include <cstdio>
#include <thread>
#include <vector>
__attribute__((noinline)) long worker(int id) { long s = 0; for (int i = 0; i < 20000; ++i) s += (i * id) % 7; return s; }
int main() {
  long r[3] = {0, 0, 0};
  std::vector<std::thread> ts;
  for (int k = 0; k < 3; ++k) ts.emplace_back([&r, k] { r[k] = worker(k + 1); });
  for (auto& t : ts) t.join();
  std::printf("%ld\n", r[0] + r[1] + r[2]);
  return 0;
}
)"}};

// A header function inlined into a function of another file: its costs appear under fi=.
inline const std::map<std::string, std::string> kInline = {
    {"inl.hpp", R"(
inline __attribute__((always_inline)) int mix(int a, int b) { int s = 0; for (int i = 0; i < a; ++i) s += (i * b) ^ a; return s; }
)"},
    {"user.cpp", R"(
#include "inl.hpp"
__attribute__((noinline)) int user_a(int x) { return mix(x, 3) + 1; }
)"},
    {"main.cpp", R"(
int user_a(int);
#include <cstdio>
int main(int argc, char**) { std::printf("%d\n", user_a(1000 + argc)); return 0; }
)"}};

// Many functions, so that name compression matters.
inline std::map<std::string, std::string> many_functions(int n) {
  std::string s = "#include <cstdio>\n";
  for (int i = 0; i < n; ++i)
    s += "__attribute__((noinline)) int many_f" + std::to_string(i) + "(int x) { return x * " + std::to_string(i + 3) + " + " + std::to_string(i) + "; }\n";
  s += "int main() { int x = 1;\n";
  for (int i = 0; i < n; ++i) s += "  x = many_f" + std::to_string(i) + "(x) & 0xffff;\n";
  s += "  std::printf(\"%d\\n\", x); return 0; }\n";
  return {{"many.cpp", s}};
}

}  // namespace adequa::callgrind::testing
