#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "algorithms/synth/synth.hpp"
#include "harness/exec/executor.hpp"
#include "harness/exec/recorders.hpp"
#include "harness/exec/session.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/signal.hpp"

using namespace adequa;
namespace fs = std::filesystem;

namespace {

// A device memory space for tests: data lives behind Buffer::device, never in Buffer::host, so
// a block on the host could not read it without the executor's transfer.
class FakeDeviceMemory final : public MemorySpace {
 public:
  explicit FakeDeviceMemory(std::string n) : name_(std::move(n)) {}
  const std::string& name() const override { return name_; }
  bool is_host() const override { return false; }
  void allocate(Buffer& b, std::size_t bytes) override {
    b.space = name_;
    b.bytes = bytes;
    if (!b.device) b.device = std::make_shared<std::vector<std::byte>>();
    auto& v = *std::static_pointer_cast<std::vector<std::byte>>(b.device);
    if (v.size() < bytes) v.resize(bytes);
    b.host.clear();
  }
  void copy_to_host(const Buffer& src, Buffer& dst) override {
    dst.space = "host";
    dst.bytes = src.bytes;
    dst.host.resize(src.bytes);
    auto& v = *std::static_pointer_cast<std::vector<std::byte>>(src.device);
    if (src.bytes) std::memcpy(dst.host.data(), v.data(), src.bytes);
    ++downloads;
  }
  void copy_from_host(const Buffer& src, Buffer& dst) override {
    allocate(dst, src.bytes);
    auto& v = *std::static_pointer_cast<std::vector<std::byte>>(dst.device);
    if (src.bytes) std::memcpy(v.data(), src.host.data(), src.bytes);
    ++uploads;
  }
  std::atomic<int> uploads{0}, downloads{0};

 private:
  std::string name_;
};

std::shared_ptr<FakeDeviceMemory> g_dev;

void register_fake_device() {
  static bool done = [] {
    UnitRegistry::instance().add(
        "fakedev", [](const UnitSpec& s, std::shared_ptr<MemorySpace> m) { return std::make_unique<Unit>(s, std::move(m)); },
        [](const UnitSpec& s) {
          g_dev = std::make_shared<FakeDeviceMemory>(s.memory);
          return g_dev;
        });
    return true;
  }();
  (void)done;
}

std::vector<std::byte>& dev_bytes(const Buffer& b) { return *std::static_pointer_cast<std::vector<std::byte>>(b.device); }

// src -> twice -> {sum, keep}; twice also feeds itself the previous frame's value (delay 1).
// Values are int64 so every mapping must give identical results.
Graph value_graph(const std::vector<std::string>& twice_kinds) {
  Graph g;
  g.name = "values";
  g.add_block({.id = "src", .kinds = {"cpu"}, .outputs = {{"v", "i64"}}});
  g.add_block({.id = "twice", .kinds = twice_kinds, .inputs = {{"v", "i64"}, {"prev", "i64"}}, .outputs = {{"v", "i64"}}});
  g.add_block({.id = "sum", .kinds = {"cpu", "cpu_pool"}, .inputs = {{"a", "i64"}, {"b", "i64"}}, .outputs = {{"s", "i64"}}});
  g.add_block({.id = "keep", .kinds = {"cpu"}, .inputs = {{"t", "i64"}}});
  g.connect("src", "v", "twice", "v", 8);
  g.connect("twice", "v", "twice", "prev", 8, 1);
  g.connect("twice", "v", "sum", "a", 8);
  g.connect("src", "v", "sum", "b", 8);
  g.connect("twice", "v", "keep", "t", 8);
  return g;
}

struct ValueResults {
  std::mutex mu;
  std::map<std::pair<int, std::int64_t>, std::int64_t> sums;  // (run, frame) -> value
};

class ValueBlock final : public BlockImpl {
 public:
  ValueBlock(std::string id, ValueResults* r) : id_(std::move(id)), r_(r) {}
  static std::int64_t read(const Buffer& b) {
    if (b.bytes == 0) return 0;
    std::int64_t v;
    std::memcpy(&v, b.device ? dev_bytes(b).data() : b.host.data(), 8);
    return v;
  }
  static void write(BlockContext& ctx, const char* port, std::int64_t v) {
    Buffer& b = ctx.output(port, 8);
    std::memcpy(b.device ? dev_bytes(b).data() : b.host.data(), &v, 8);
  }
  void process(BlockContext& ctx) override {
    if (id_ == "src") write(ctx, "v", ctx.frame() * 10 + 1);
    if (id_ == "twice") write(ctx, "v", 2 * read(ctx.input("v")) + read(ctx.input("prev")));
    if (id_ == "sum") {
      std::int64_t s = read(ctx.input("a")) + read(ctx.input("b"));
      write(ctx, "s", s);
      std::lock_guard lk(r_->mu);
      r_->sums[{ctx.run(), ctx.frame()}] = s;
    }
  }

 private:
  std::string id_;
  ValueResults* r_;
};

Platform test_platform() {
  Platform p = Platform::local_default(false);
  p.units[1].threads = 2;
  p.units.push_back({"dev0", "fakedev", "dev", 1, 0, 0, json::object()});
  p.links.push_back({"host", "dev", 5, 1});
  p.links.push_back({"dev", "host", 5, 1});
  return p;
}

struct EventLog final : Observer {
  std::mutex mu;
  std::vector<BlockEvent> blocks;
  std::vector<TransferEvent> xfers;
  std::vector<RunInfo> runs;
  void on_block_end(const BlockEvent& e) override {
    std::lock_guard lk(mu);
    blocks.push_back(e);
  }
  void on_transfer_end(const TransferEvent& e) override {
    std::lock_guard lk(mu);
    xfers.push_back(e);
  }
  void on_run_end(const RunInfo& r) override {
    std::lock_guard lk(mu);
    runs.push_back(r);
  }
};

std::map<std::pair<int, std::int64_t>, std::int64_t> run_values(const Mapping& m, const std::string& model, int runs = 2,
                                                                std::int64_t frames = 12, EventLog* log = nullptr) {
  register_fake_device();
  static const Graph g = value_graph({"cpu", "fakedev"});  // outlives the events the log keeps
  static const Platform p = test_platform();
  ValueResults r;
  Executor ex(g, p, m, [&](const BlockSpec& b, Unit&) { return std::make_unique<ValueBlock>(b.id, &r); });
  if (log) ex.add_observer(log);
  ExecOptions o;
  o.model = model;
  o.runs = runs;
  o.frames = frames;
  o.depth = 3;
  o.progress = false;
  ex.execute(o);
  return r.sums;
}

Mapping mapping(std::map<std::string, std::string> a) {
  Mapping m;
  m.assignment = std::move(a);
  return m;
}

}  // namespace

TEST(Executor, EveryMappingAndModelGivesTheSameValues) {
  auto ref = run_values(mapping({{"src", "cpu0"}, {"twice", "cpu0"}, {"sum", "cpu0"}, {"keep", "cpu0"}}), "sync");
  ASSERT_EQ(ref.size(), 24u);
  // frame 0: src 1, twice 2, sum 3; frame 1: src 11, twice 22 + 2 = 24, sum 35.
  EXPECT_EQ((ref[{0, 0}]), 3);
  EXPECT_EQ((ref[{0, 1}]), 35);
  EXPECT_EQ((ref[{1, 1}]), 35);  // state does not leak from run to run
  for (const char* model : {"sync", "async"})
    for (const char* twice : {"cpu0", "dev0"})
      for (const char* sum : {"cpu0", "pool0"})
        EXPECT_EQ(run_values(mapping({{"src", "cpu0"}, {"twice", twice}, {"sum", sum}, {"keep", "cpu0"}}), model), ref)
            << model << " twice@" << twice << " sum@" << sum;
}

TEST(Executor, TransfersOncePerBufferAndDestinationSpace) {
  EventLog log;
  run_values(mapping({{"src", "cpu0"}, {"twice", "dev0"}, {"sum", "cpu0"}, {"keep", "cpu0"}}), "sync", 1, 5, &log);
  // Per frame: src.v host->dev (for twice), twice.v dev->host once (served to sum and keep);
  // the delay edge twice->twice stays on the device.
  std::map<std::string, int> count;
  for (const auto& x : log.xfers) {
    count[x.label()]++;
    EXPECT_EQ(x.bytes, 8u);
    EXPECT_EQ(x.bytes, x.edge->bytes);  // actual bytes equal the declared edge size
    EXPECT_LE(x.start_ns, x.end_ns);
  }
  EXPECT_EQ(count["xfer:host->dev:src.v"], 5);
  EXPECT_EQ(count["xfer:dev->host:twice.v"], 5);
  EXPECT_EQ(count.size(), 2u);
}

// One copy of a device output serves a delayed and an undelayed consumer on the host: the copy is
// made for the undelayed one on the producing frame, and its record names that consumer's edge
// (the delayed edge was declared first, so naming "the first edge" would misattribute it).
TEST(Executor, SharedCopyIsRecordedUnderTheEdgeThatMadeIt) {
  register_fake_device();
  Graph g;
  g.add_block({.id = "src", .kinds = {"cpu"}, .outputs = {{"v", "i64"}}});
  g.add_block({.id = "d", .kinds = {"fakedev"}, .inputs = {{"v", "i64"}}, .outputs = {{"v", "i64"}}});
  g.add_block({.id = "later", .kinds = {"cpu"}, .inputs = {{"v", "i64"}}});
  g.add_block({.id = "now", .kinds = {"cpu"}, .inputs = {{"v", "i64"}}});
  g.connect("src", "v", "d", "v", 8);
  g.connect("d", "v", "later", "v", 8, 1);
  g.connect("d", "v", "now", "v", 8);
  const Platform p = test_platform();
  struct Pass : BlockImpl {
    explicit Pass(bool out) : out_(out) {}
    void process(BlockContext& c) override {
      if (out_) c.output("v", 8);
    }
    bool out_;
  };
  Executor ex(g, p, mapping({{"src", "cpu0"}, {"d", "dev0"}, {"later", "cpu0"}, {"now", "cpu0"}}),
              [](const BlockSpec& b, Unit&) { return std::make_unique<Pass>(!b.outputs.empty()); });
  EventLog log;
  ex.add_observer(&log);
  ExecOptions o;
  o.frames = 6;
  o.progress = false;
  ex.execute(o);
  std::vector<std::int64_t> frames;
  for (const auto& x : log.xfers) {
    if (x.from_space != "dev") continue;
    EXPECT_EQ(x.edge->to, "now");
    EXPECT_EQ(x.edge->delay, 0);
    frames.push_back(x.frame);
  }
  EXPECT_EQ(frames, (std::vector<std::int64_t>{0, 1, 2, 3, 4, 5}));  // once per produced frame
}

TEST(Executor, SyncRunsBlocksInTopologicalOrderOnOneThread) {
  EventLog log;
  run_values(mapping({{"src", "cpu0"}, {"twice", "cpu0"}, {"sum", "pool0"}, {"keep", "cpu0"}}), "sync", 1, 4, &log);
  ASSERT_EQ(log.blocks.size(), 16u);
  for (std::size_t i = 1; i < log.blocks.size(); ++i) EXPECT_GE(log.blocks[i].start_ns, log.blocks[i - 1].end_ns);
  EXPECT_EQ(log.blocks[0].block->id, "src");
  EXPECT_EQ(log.blocks[1].block->id, "twice");
}

TEST(Executor, AsyncRespectsDependenciesAndDepth) {
  EventLog log;
  auto vals = run_values(mapping({{"src", "cpu0"}, {"twice", "dev0"}, {"sum", "pool0"}, {"keep", "cpu0"}}), "async", 1, 30, &log);
  EXPECT_EQ(vals.size(), 30u);
  std::map<std::pair<std::string, std::int64_t>, BlockEvent> ev;
  for (const auto& e : log.blocks) ev.emplace(std::make_pair(e.block->id, e.frame), e);
  for (std::int64_t f = 0; f < 30; ++f) {
    EXPECT_GE(ev.at({"twice", f}).start_ns, ev.at({"src", f}).end_ns);
    EXPECT_GE(ev.at({"sum", f}).start_ns, ev.at({"twice", f}).end_ns);
    if (f > 0) {
      EXPECT_GE(ev.at({"twice", f}).start_ns, ev.at({"twice", f - 1}).end_ns);
    }
    // depth 3: frame f cannot start before frame f-3 has finished everywhere
    if (f >= 3) {
      EXPECT_GE(ev.at({"src", f}).start_ns, ev.at({"keep", f - 3}).start_ns);
    }
  }
}

TEST(Executor, BlockFailureSurfacesAsException) {
  Graph g;
  g.add_block({.id = "A", .kinds = {"cpu"}});
  Platform p = Platform::local_default(false);
  struct Boom : BlockImpl {
    void process(BlockContext& c) override {
      if (c.frame() == 2) throw std::runtime_error("boom at frame 2");
    }
  };
  for (const char* model : {"sync", "async"}) {
    Executor ex(g, p, mode_mapping("cpu", g, p), [](const BlockSpec&, Unit&) { return std::make_unique<Boom>(); });
    ExecOptions o;
    o.model = model;
    o.frames = 5;
    o.progress = false;
    EXPECT_THROW(ex.execute(o), std::runtime_error) << model;
  }
}

TEST(Executor, RejectsBadOptionsAndMappings) {
  Graph g = value_graph({"cpu"});
  Platform p = Platform::local_default(false);
  Mapping m = mode_mapping("cpu", g, p);
  m.assignment["twice"] = "pool0";  // twice has no cpu_pool implementation
  EXPECT_THROW(Executor(g, p, m, nullptr), InputError);
  ExecOptions o;
  o.model = "parallel";
  EXPECT_THROW(o.validate(), InputError);
  o.model = "sync";
  o.frames = 0;
  EXPECT_THROW(o.validate(), InputError);
}

TEST(ThreadPool, ParallelForCoversRangeOnceWithStableChunks) {
  ThreadPool pool(3);
  for (std::size_t n : {0u, 1u, 2u, 7u, 1000u}) {
    std::vector<std::atomic<int>> hits(n);
    std::vector<int> chunk_of(n, -1);
    pool.parallel_for(n, [&](std::size_t b, std::size_t e, int c) {
      for (std::size_t i = b; i < e; ++i) {
        hits[i]++;
        chunk_of[i] = c;
      }
    });
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(hits[i].load(), 1);
    for (std::size_t i = 1; i < n; ++i) EXPECT_LE(chunk_of[i - 1], chunk_of[i]);
  }
  EXPECT_THROW(pool.parallel_for(10, [](std::size_t b, std::size_t, int) {
    if (b > 0) throw std::runtime_error("x");
  }),
               std::runtime_error);
}

// ---- recorders through a whole session -----------------------------------------------------

namespace {
fs::path fresh_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("adequa_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}
std::vector<std::vector<std::string>> read_csv(const fs::path& f) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(read_text_file(f));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}
}  // namespace

TEST(Session, WritesRecordsSummaryTraceAndProfile) {
  synth::SynthOptions so;
  so.blocks = 5;
  so.seed = 7;
  so.max_mflop = 0.2;
  so.max_stream_mib = 0.1;
  synth::SynthAlgorithm algo(synth::make_synthetic_graph(so));
  Platform p = Platform::local_default(false);
  SessionOptions o;
  o.exec.runs = 3;
  o.exec.frames = 10;
  o.exec.warmup = 2;
  o.exec.progress = false;
  o.out = fresh_dir("session");
  o.name = "synth";
  o.mode = "cpu";
  json s = run_session(algo, p, mode_mapping("cpu", algo.graph(), p), o);
  EXPECT_EQ(s["runs_complete"], 3);
  EXPECT_EQ(s["format"], "adequa.run/1");

  auto rows = read_csv(o.out / "records.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], (std::vector<std::string>{"run", "frame", "block", "unit", "start_ns", "end_ns", "bytes", "device_ns"}));
  EXPECT_EQ(rows.size(), 1u + 3 * 10 * 5);  // warm-up frames are not recorded
  std::set<std::string> frames;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    EXPECT_LE(std::stoll(rows[i][4]), std::stoll(rows[i][5]));
    frames.insert(rows[i][1]);
  }
  EXPECT_EQ(*frames.begin(), "10");  // frames 2..11 (0, 1 were warm-up)
  EXPECT_EQ(frames.size(), 10u);

  // Statistics agree with the records.
  double sum = 0;
  int n = 0;
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i][2] == "B0") {
      sum += double(std::stoll(rows[i][5]) - std::stoll(rows[i][4])) * 1e-6;
      ++n;
    }
  const json& b0 = s["stats"]["blocks"]["B0"]["time_ms"];
  EXPECT_EQ(b0["n"], n);
  EXPECT_NEAR(b0["mean"].get<double>(), sum / n, 1e-9);
  EXPECT_LE(b0["median"].get<double>(), b0["p95"].get<double>());
  EXPECT_EQ(s["stats"]["frame_ms"]["n"], 30);

  // The trace parses back: one complete event per record, one named track per unit.
  json t = load_json_file(o.out / "trace.json");
  int x = 0, names = 0;
  for (const auto& e : t["traceEvents"]) {
    if (e["ph"] == "X") {
      ++x;
      EXPECT_GE(e["dur"].get<double>(), 0.0);
      EXPECT_TRUE(e.contains("ts"));
    }
    if (e["ph"] == "M" && e["name"] == "thread_name") {
      ++names;
      EXPECT_EQ(e["args"]["name"], "cpu0");
    }
  }
  EXPECT_EQ(x, 3 * 12 * 5);  // the trace keeps warm-up frames, marked cat "warmup"
  EXPECT_EQ(names, 1);

  json prof = load_json_file(o.out / "profile.json");
  EXPECT_EQ(prof["format"], "adequa.profile/1");
  EXPECT_EQ(prof["blocks"]["B0"]["time_ms"]["cpu"]["n"], 30);
  for (const char* f : {"graph.json", "mapping.json", "platform.json", "summary.json"}) EXPECT_TRUE(fs::exists(o.out / f)) << f;
  for (const auto& e : fs::directory_iterator(o.out)) EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos);
  fs::remove_all(o.out);
}

TEST(Session, InterruptKeepsCompletedRunsAndMarksThePartialOne) {
  struct Interrupter final : Observer {
    void on_frame_end(int run, std::int64_t frame) override {
      if (run == 1 && frame == 4) request_interrupt();
    }
  } interrupter;
  synth::SynthOptions so;
  so.blocks = 3;
  so.max_mflop = 0.1;
  so.max_stream_mib = 0.01;
  synth::SynthAlgorithm algo(synth::make_synthetic_graph(so));
  Platform p = Platform::local_default(false);
  SessionOptions o;
  o.exec.runs = 4;
  o.exec.frames = 20;
  o.exec.progress = false;
  o.out = fresh_dir("interrupt");
  o.extra = {&interrupter};
  clear_interrupt();
  EXPECT_THROW(run_session(algo, p, mode_mapping("cpu", algo.graph(), p), o), Interrupted);
  clear_interrupt();
  json s = load_json_file(o.out / "summary.json");
  ASSERT_EQ(s["runs"].size(), 2u);
  EXPECT_EQ(s["runs"][0]["status"], "complete");
  EXPECT_EQ(s["runs"][1]["status"], "partial");
  EXPECT_EQ(s["runs"][1]["frames_done"], 5);
  EXPECT_TRUE(s["interrupted"].get<bool>());
  EXPECT_EQ(s["stats"]["blocks"]["B0"]["time_ms"]["n"], 20);  // only the complete run is averaged
  auto rows = read_csv(o.out / "records.csv");
  EXPECT_EQ(rows.size(), 1u + 20 * 3);
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i][0], "0");
  std::string partial = read_text_file(o.out / "records.partial.csv");
  EXPECT_EQ(partial.rfind("# partial: run 1 interrupted after 5 of 20 frames", 0), 0u) << partial;
  fs::remove_all(o.out);
}

TEST(Synth, GraphsAreDeterministicLayeredAndRunnable) {
  synth::SynthOptions o;
  o.blocks = 40;
  o.seed = 3;
  Graph a = synth::make_synthetic_graph(o), b = synth::make_synthetic_graph(o);
  EXPECT_EQ(a.to_json(), b.to_json());
  o.seed = 4;
  EXPECT_NE(synth::make_synthetic_graph(o).to_json(), a.to_json());
  EXPECT_EQ(a.blocks.size(), 40u);
  EXPECT_NO_THROW(a.validate());
  for (const auto& bl : a.blocks) {
    EXPECT_GT(bl.params["flops"].get<std::uint64_t>(), 0u);
    EXPECT_TRUE(bl.has_kind("cpu") && bl.has_kind("cpu_pool"));
  }
  std::map<std::string, std::uint64_t> out_bytes;
  for (const auto& e : a.edges) {
    EXPECT_EQ(e.bytes % 8, 0u);
    auto [it, fresh] = out_bytes.emplace(e.from + "." + e.port, e.bytes);
    EXPECT_EQ(it->second, e.bytes) << "edges leaving one port carry the same data";
  }
}
