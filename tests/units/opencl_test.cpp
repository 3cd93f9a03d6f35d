// The opencl unit on whatever OpenCL runtime the machine has (POCL on CI): device memory, kernel
// builds, transfers recorded with their bytes, and identical results under every mapping.
#include <gtest/gtest.h>

#include <filesystem>

#include "algorithms/synth/synth.hpp"
#include "harness/exec/recorders.hpp"
#include "harness/exec/session.hpp"
#include "harness/units/calibrate.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

using namespace adequa;
namespace fs = std::filesystem;

#ifdef ADEQUA_HAVE_OPENCL
namespace {
bool have_device() { return !ocl::list_devices().empty(); }
#define REQUIRE_OPENCL() \
  if (!have_device()) GTEST_SKIP() << "no OpenCL device on this machine"

struct XferLog final : Observer {
  std::mutex mu;
  std::vector<TransferEvent> xfers;
  // The unit's kind is copied when the event arrives: the units die with the session, before
  // the test looks at the log (keeping the Unit* was a use-after-free found by ASan and TSan).
  struct Block {
    std::string unit_kind;
    std::int64_t device_ns;
  };
  std::vector<Block> blocks;
  void on_transfer_end(const TransferEvent& e) override {
    std::lock_guard lk(mu);
    xfers.push_back(e);
  }
  void on_block_end(const BlockEvent& e) override {
    std::lock_guard lk(mu);
    blocks.push_back({e.unit->kind(), std::int64_t(e.device_ns)});
  }
};
}  // namespace

TEST(OpenCl, DeviceMemoryRoundTrip) {
  REQUIRE_OPENCL();
  auto dev = std::make_shared<ocl::Device>(json::object(), "ocl0");
  ocl::DeviceMemory m("ocl0", dev);
  Buffer host, d, back;
  std::vector<std::uint32_t> v(1000);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::uint32_t(i * 2654435761u);
  host.assign<std::uint32_t>(v);
  m.copy_from_host(host, d);
  EXPECT_EQ(d.space, "ocl0");
  EXPECT_TRUE(d.host.empty());
  EXPECT_GE(d.device_capacity, 4000u);
  m.copy_to_host(d, back);
  ASSERT_EQ(back.bytes, 4000u);
  EXPECT_EQ(std::vector<std::uint32_t>(back.view<std::uint32_t>().begin(), back.view<std::uint32_t>().end()), v);
}

TEST(OpenCl, SelectionErrorsNameWhatWasLookedFor) {
  REQUIRE_OPENCL();
  try {
    ocl::Device d(json{{"device", "no-such-gpu"}}, "gpu7");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unit gpu7: device: found no device named like \"no-such-gpu\""), std::string::npos) << e.what();
  }
  EXPECT_THROW(ocl::Device(json{{"platform", 99}}, "gpu7"), InputError);
}

TEST(OpenCl, BuildErrorsCarryTheLog) {
  REQUIRE_OPENCL();
  Platform p = Platform::local_default(true);
  auto units = UnitRegistry::instance().make_units(p);
  auto* u = dynamic_cast<ocl::OpenClUnit*>(units.back().get());
  ASSERT_NE(u, nullptr);
  try {
    u->program("broken", "__kernel void k(__global int* x) { x[0] = undefined_name; }");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("undefined_name"), std::string::npos) << e.what();
  }
}

TEST(OpenCl, EveryMappingOfASyntheticGraphGivesTheSameOutputs) {
  REQUIRE_OPENCL();
  synth::SynthOptions so;
  so.blocks = 4;
  so.seed = 11;
  so.max_mflop = 0.2;
  so.max_stream_mib = 0.25;
  so.max_edge_bytes = 64 * 1024;
  synth::SynthAlgorithm algo(synth::make_synthetic_graph(so));
  const Graph& g = algo.graph();
  Platform p = Platform::local_default(true);
  std::string reference;
  for (int mask = 0; mask < (1 << g.blocks.size()); ++mask) {
    Mapping m;
    for (std::size_t i = 0; i < g.blocks.size(); ++i) m.assignment[g.blocks[i].id] = (mask >> i) & 1 ? "ocl0" : "cpu0";
    XferLog log;
    SessionOptions o;
    o.exec.frames = 3;
    o.exec.warmup = 1;
    o.exec.progress = false;
    o.exec.model = mask % 2 ? "async" : "sync";
    o.out = fs::temp_directory_path() / ("adequa_ocl_" + std::to_string(::getpid()) + "_" + std::to_string(mask));
    o.extra = {&log};
    o.trace = false;
    json s = run_session(algo, p, m, o);
    if (mask == 0)
      reference = s["output_checksum"];
    else
      EXPECT_EQ(s["output_checksum"], reference) << "mapping mask " << mask;
    // Each transfer carries exactly the declared bytes of its edge, and crosses memory spaces.
    for (const auto& x : log.xfers) {
      EXPECT_EQ(x.bytes, x.edge->bytes);
      EXPECT_NE(x.from_space, x.to_space);
      EXPECT_EQ(m.assignment.at(x.edge->from) == "ocl0", x.from_space == "ocl0");
    }
    std::size_t crossing = 0;
    for (const auto& e : g.edges) crossing += m.assignment.at(e.from) != m.assignment.at(e.to);
    if (crossing == 0) {
      EXPECT_TRUE(log.xfers.empty());
    }
    for (const auto& b : log.blocks) {
      if (b.unit_kind == "opencl") {
        EXPECT_GE(b.device_ns, 0) << "device time recorded";
      }
    }
    if (mask == (1 << g.blocks.size()) - 1) {
      EXPECT_FALSE(s["units"]["ocl0"]["builds"].empty());
    }
    fs::remove_all(o.out);
  }
}

TEST(OpenCl, CalibrationFitsLinksBothWays) {
  REQUIRE_OPENCL();
  CalibrationOptions o;
  o.repeats = 3;
  o.max_bytes = 1 << 20;
  Platform p = calibrate_local(o);
  ASSERT_NE(p.link("host", "ocl0"), nullptr);
  ASSERT_NE(p.link("ocl0", "host"), nullptr);
  EXPECT_GT(p.link("host", "ocl0")->bandwidth_gbps, 0.0);
  EXPECT_GE(p.link("ocl0", "host")->latency_us, 0.0);
  EXPECT_EQ(p.extra["calibration"]["samples"].size(), 8u);  // 64 B, 256 B, ..., 1 MiB
  EXPECT_NO_THROW(Platform::from_json(p.to_json(), "x"));
}
#else
TEST(OpenCl, NotBuilt) { GTEST_SKIP() << "built without OpenCL"; }
#endif
