#include <gtest/gtest.h>

#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"
#include "harness/model/platform.hpp"
#include "harness/model/profile.hpp"
#include "harness/util/error.hpp"

using namespace adequa;

namespace {

Graph chain3() {
  Graph g;
  g.name = "chain";
  g.add_block({.id = "A", .group = "front", .kinds = {"cpu"}, .outputs = {{"img", "u8[]"}}});
  g.add_block({.id = "B", .group = "front", .kinds = {"cpu", "opencl"}, .inputs = {{"img", "u8[]"}}, .outputs = {{"feat", "f32[]"}}});
  g.add_block({.id = "C", .group = "back", .kinds = {"cpu"}, .inputs = {{"feat", "f32[]"}}});
  g.connect("A", "img", "B", "img", 1000);
  g.connect("B", "feat", "C", "feat", 400);
  return g;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Graph, JsonRoundTripIsIdentical) {
  Graph g = chain3();
  g.blocks[1].functions = {"compare", "normalise"};
  g.blocks[1].splittable = true;
  g.blocks[2].activation = 0.25;
  g.blocks[0].io = true;
  json j = g.to_json();
  EXPECT_EQ(j["format"], "adequa.graph/1");
  EXPECT_EQ(j["blocks"][0]["io"], true);
  EXPECT_FALSE(j["blocks"][1].contains("io"));
  Graph back = Graph::from_json(j, "mem");
  EXPECT_EQ(back.to_json(), j);
  EXPECT_TRUE(back.blocks[0].io);
  EXPECT_FALSE(back.blocks[2].io);
  EXPECT_EQ(back.blocks[1].functions.size(), 2u);
  EXPECT_TRUE(back.blocks[1].splittable);
  EXPECT_DOUBLE_EQ(back.blocks[2].activation, 0.25);
}

TEST(Graph, TopologicalOrderIsDeterministic) {
  Graph g;
  for (const char* id : {"D", "C", "B", "A"}) g.add_block({.id = id, .kinds = {"cpu"}});
  g.connect("A", "out", "D", "a", 1);
  g.connect("B", "out", "D", "b", 1);
  g.connect("D", "out", "C", "d", 1);
  auto order = g.topological_order();
  std::vector<std::string> ids;
  for (auto i : order) ids.push_back(g.blocks[i].id);
  EXPECT_EQ(ids, (std::vector<std::string>{"B", "A", "D", "C"}));
}

TEST(Graph, CycleIsNamed) {
  Graph g = chain3();
  g.blocks[0].inputs = {{"back", "f32[]"}};
  g.blocks[2].outputs = {{"back", "f32[]"}};
  g.connect("C", "back", "A", "back", 8);
  std::string msg = error_of([&] { g.validate("g.json"); });
  EXPECT_NE(msg.find("cycle A -> B -> C -> A"), std::string::npos) << msg;
  // The same edge with a delay is state carried between frames: valid.
  g.edges.back().delay = 1;
  EXPECT_NO_THROW(g.validate("g.json"));
}

TEST(Graph, ValidationErrorsNameTheProblem) {
  {
    Graph g = chain3();
    g.connect("A", "img", "Z", "img", 1);
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("unknown block \"Z\""), std::string::npos);
  }
  {
    Graph g = chain3();
    g.edges[0].port = "nope";
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("no output port \"nope\""), std::string::npos);
  }
  {
    Graph g = chain3();
    g.blocks[1].inputs["img"] = "f64[]";
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("port types differ"), std::string::npos);
  }
  {
    Graph g = chain3();
    g.blocks[2].inputs["extra"] = "u8[]";
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("input port \"extra\" (u8[]) fed by no edge"), std::string::npos);
  }
  {
    Graph g = chain3();
    g.connect("A", "img", "B", "img", 1);
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("fed by a second edge"), std::string::npos);
  }
  {
    Graph g = chain3();
    g.add_block({.id = "B", .kinds = {"cpu"}});
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("duplicate block id \"B\""), std::string::npos);
  }
  {
    Graph g = chain3();
    g.blocks[2].kinds.clear();
    EXPECT_NE(error_of([&] { g.validate("g"); }).find("with no implementation"), std::string::npos);
  }
}

TEST(Graph, PortlessBlocksAcceptAnyPort) {
  Graph g;
  g.add_block({.id = "A", .kinds = {"cpu"}});
  g.add_block({.id = "B", .kinds = {"cpu"}});
  g.connect("A", "whatever", "B", "anything", 10);
  EXPECT_NO_THROW(g.validate());
}

TEST(Graph, JsonErrorsNameFileKeyAndExpectation) {
  EXPECT_NE(error_of([] { Graph::from_json(json{{"format", "adequa.platform/1"}}, "g.json"); }).find("g.json: format: found string \"adequa.platform/1\", expected \"adequa.graph/1\""),
            std::string::npos);
  EXPECT_NE(error_of([] { Graph::from_json(json{{"format", "adequa.graph/1"}, {"edges", json::array()}}, "g.json"); }).find("g.json: blocks: found no such key"),
            std::string::npos);
  json j = chain3().to_json();
  j["blocks"][1]["kinds"] = "cpu";
  EXPECT_NE(error_of([&] { Graph::from_json(j, "g.json"); }).find("blocks[1].kinds: found string \"cpu\", expected an array"), std::string::npos);
  j = chain3().to_json();
  j["edges"][0]["bytes"] = 1.5;
  EXPECT_NE(error_of([&] { Graph::from_json(j, "g.json"); }).find("edges[0].bytes: found number 1.5, expected an integer"), std::string::npos);
  j = chain3().to_json();
  j["blocks"][0]["colour"] = "red";
  EXPECT_NE(error_of([&] { Graph::from_json(j, "g.json"); }).find("unknown key \"colour\""), std::string::npos);
  EXPECT_NE(error_of([] { parse_json("{\n \"a\": 1,\n }", "x.json"); }).find("x.json:3: found invalid JSON"), std::string::npos);
  // Regression (fuzz_graph): a number that overflows a double is bad input, not a crash.
  EXPECT_NE(error_of([] { parse_json("11E1111111020", "x.json"); }).find("x.json: found invalid JSON"), std::string::npos);
}

TEST(Graph, DotColoursUnitsAndLabelsCrossMemoryEdges) {
  Graph g = chain3();
  DotOptions d;
  d.assignment = {{"A", "cpu0"}, {"B", "gpu0"}, {"C", "cpu0"}};
  d.unit_memory = {{"cpu0", "host"}, {"gpu0", "device"}};
  std::string dot = to_dot(g, d);
  EXPECT_NE(dot.find("digraph \"chain\""), std::string::npos);
  EXPECT_NE(dot.find("\"B\" [label=\"B\\n@gpu0\""), std::string::npos) << dot;
  EXPECT_NE(dot.find("1000 B host->device"), std::string::npos) << dot;
  EXPECT_NE(dot.find("400 B device->host"), std::string::npos) << dot;
  EXPECT_NE(dot.find("subgraph cluster_"), std::string::npos);  // group "front" has two blocks
  // Without a mapping no edge is marked as a transfer.
  EXPECT_EQ(to_dot(g).find("color=red"), std::string::npos);
}

TEST(Platform, ValidatesLinksAndComputesTransfers) {
  json j = {{"format", "adequa.platform/1"},
            {"name", "lap"},
            {"units", {{{"id", "cpu0"}, {"kind", "cpu"}, {"memory", "host"}}, {{"id", "gpu0"}, {"kind", "opencl"}, {"memory", "dev"}}}},
            {"links", {{{"from", "host"}, {"to", "dev"}, {"latency_us", 10}, {"bandwidth_gbps", 2}}}}};
  EXPECT_NE(error_of([&] { Platform::from_json(j, "p.json"); }).find("no link from memory space \"dev\" to \"host\""), std::string::npos);
  j["links"].push_back({{"from", "dev"}, {"to", "host"}, {"latency_us", 20}, {"bandwidth_gbps", 4}});
  Platform p = Platform::from_json(j, "p.json");
  EXPECT_DOUBLE_EQ(p.transfer_ms("host", "host", 1 << 20), 0.0);
  EXPECT_NEAR(p.transfer_ms("host", "dev", 2'000'000), 0.010 + 1.0, 1e-12);
  EXPECT_NEAR(p.transfer_ms("dev", "host", 4'000'000), 0.020 + 1.0, 1e-12);
  EXPECT_EQ(Platform::from_json(p.to_json(), "x").to_json(), p.to_json());
  j["links"][1]["bandwidth_gbps"] = 0;
  EXPECT_NE(error_of([&] { Platform::from_json(j, "p.json"); }).find("links[1].bandwidth_gbps"), std::string::npos);
}

TEST(Mapping, RejectsUnknownBlocksUnitsAndKinds) {
  Graph g = chain3();
  Platform p = Platform::local_default(false);
  Mapping m = mode_mapping("cpu", g, p);
  EXPECT_NO_THROW(m.validate(g, p));
  Mapping bad = m;
  bad.assignment["X"] = "cpu0";
  EXPECT_NE(error_of([&] { bad.validate(g, p, "m.json"); }).find("m.json: assignment.X: found unknown block \"X\""), std::string::npos);
  bad = m;
  bad.assignment["C"] = "gpu9";
  EXPECT_NE(error_of([&] { bad.validate(g, p, "m.json"); }).find("unknown unit \"gpu9\""), std::string::npos);
  bad = m;
  bad.assignment["C"] = "pool0";
  EXPECT_NE(error_of([&] { bad.validate(g, p, "m.json"); }).find("which block C has no implementation for"), std::string::npos);
  bad = m;
  bad.assignment.erase("A");
  EXPECT_NE(error_of([&] { bad.validate(g, p, "m.json"); }).find("no unit for block \"A\""), std::string::npos);
  EXPECT_EQ(Mapping::from_json(m.to_json(), "x").assignment, m.assignment);
}

TEST(Profile, RoundTripAndBareNumbers) {
  json j = {{"format", "adequa.profile/1"},
            {"blocks", {{"FB1", {{"group", "Local view"}, {"time_ms", {{"cpu", 1.5}, {"opencl", {{"mean", 0.5}, {"std", 0.1}, {"n", 20}}}}},
                                 {"events", {{"Ir", 100}, {"Dr", 40}}}}}}}};
  Profile p = Profile::from_json(j, "p.json");
  EXPECT_DOUBLE_EQ(p.blocks["FB1"].time_ms["cpu"].mean, 1.5);
  EXPECT_EQ(p.blocks["FB1"].time_ms["opencl"].n, 20u);
  EXPECT_EQ(p.blocks["FB1"].events["Dr"], 40u);
  Profile q = Profile::from_json(p.to_json(), "q");
  EXPECT_EQ(q.to_json(), p.to_json());
  j["blocks"]["FB1"]["time_ms"]["cpu"] = -1;
  EXPECT_NE(error_of([&] { Profile::from_json(j, "p.json"); }).find("p.json: blocks.FB1.time_ms.cpu: found number -1, expected a time >= 0"),
            std::string::npos);
}

// Issue 23: the validator's cycle search was recursive and a 50 000-block chain overflowed the stack.
TEST(Graph, LongChainsValidateAndLongCyclesAreNamed) {
  constexpr int n = 50000;
  Graph g;
  for (int i = 0; i < n; ++i) g.add_block({.id = "B" + std::to_string(i), .kinds = {"cpu"}});
  for (int i = 0; i + 1 < n; ++i) g.connect("B" + std::to_string(i), "out", "B" + std::to_string(i + 1), "in", 8);
  EXPECT_NO_THROW(g.validate("chain"));
  EXPECT_EQ(g.topological_order().size(), std::size_t(n));
  g.connect("B" + std::to_string(n - 1), "out", "B0", "in", 8);
  std::string e = error_of([&] { g.validate("chain"); });
  EXPECT_NE(e.find("a cycle B0 -> B1 -> B2"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), 1000u) << "the cycle is abbreviated";
}

TEST(Graph, NumbersOutsideTheirBoundsAreRefused) {
  auto load = [](const std::string& text) { return error_of([&] { Graph::from_json(parse_json(text, "g.json"), "g.json"); }); };
  const std::string head = R"({"format": "adequa.graph/1", "blocks": [{"id": "A", "kinds": ["cpu"])";
  const std::string tail = R"(}, {"id": "B", "kinds": ["cpu"]}], "edges": [{"from": "A", "to": "B", "bytes": 8}]})";
  EXPECT_NE(load(head + R"(, "params": {"flops": 1e30})" + tail).find("params.flops: found number 1e+30"), std::string::npos);
  EXPECT_NE(load(head + R"(, "params": {"stream_bytes": "lots"})" + tail).find("params.stream_bytes: found string \"lots\""), std::string::npos);
  EXPECT_NE(load(head + R"(, "params": {"flops": 18446744073709551615})" + tail).find("params.flops"), std::string::npos);
  EXPECT_NE(load(head + R"(, "params": {"spin_us": -1})" + tail).find("params.spin_us"), std::string::npos);
  EXPECT_EQ(load(head + R"(, "params": {"flops": 1000, "stream_bytes": 64, "spin_us": {"cpu": 5}})" + tail), "");
  const std::string blocks = R"({"format": "adequa.graph/1", "blocks": [{"id": "A", "kinds": ["cpu"]}, {"id": "B", "kinds": ["cpu"]}], "edges": [)";
  EXPECT_NE(load(blocks + R"({"from": "A", "to": "B", "bytes": 4611686018427387904}]})").find("edges[0].bytes"), std::string::npos);
  EXPECT_NE(load(blocks + R"({"from": "A", "to": "B", "bytes": 8, "delay": 4294967296}]})").find("edges[0].delay"), std::string::npos);
  for (const char* id : {"A\\\"B", "A,B", "A\\nB", "A\\\\B"})
    EXPECT_NE(load(std::string(R"({"format": "adequa.graph/1", "blocks": [{"id": ")") + id + R"(", "kinds": ["cpu"]}], "edges": []})")
                  .find("blocks[0].id: found block id"),
              std::string::npos)
        << id;
}

TEST(Json, DepthDuplicateKeysAndRangesAreChecked) {
  auto err = [](const std::string& text) { return error_of([&] { parse_json(text, "x.json"); }); };
  EXPECT_EQ(err(std::string(kJsonMaxDepth, '[') + std::string(kJsonMaxDepth, ']')), "");
  EXPECT_NE(err(std::string(kJsonMaxDepth + 1, '[') + std::string(kJsonMaxDepth + 1, ']')).find("nested deeper than 128 levels"), std::string::npos);
  EXPECT_NE(err(std::string(200000, '{')).find("nested deeper"), std::string::npos);
  EXPECT_NE(err("{\n\"a\": 1,\n\"a\": 2}").find("x.json:3: found the key \"a\" a second time"), std::string::npos);
  EXPECT_NE(err(R"({"a": {"b": 1, "\u0062": 2}})").find("key \"b\" a second time"), std::string::npos);
  EXPECT_EQ(err(R"({"a": {"b": 1}, "b": {"a": "\"a\""}, "c": ["a", "a"]})"), "") << "same keys in different objects, strings that look like keys";
  json j = parse_json(R"({"n": 4294967297, "u": 18446744073709551615, "f": 2.5, "big": 1e30})", "x.json");
  JsonView v(j, "x.json");
  EXPECT_NE(error_of([&] { v.at("n").get_int_in(1, 4096, "threads"); }).find("x.json: n: found number 4294967297, expected threads in [1, 4096]"), std::string::npos);
  EXPECT_NE(error_of([&] { v.at("u").get_int(); }).find("expected an integer below 2^63"), std::string::npos);
  EXPECT_NE(error_of([&] { v.at("f").get_int_in(0, 10, "a count"); }).find("expected a count in [0, 10]"), std::string::npos);
  EXPECT_NE(error_of([&] { v.at("big").get_number_in(0, 1e9, "a time"); }).find("found number 1e+30"), std::string::npos);
  EXPECT_EQ(v.at("n").get_int_in(0, 1LL << 40, "n"), 4294967297LL);
}
