#pragma once
// Shared by the RatSLAM opencl tests: the opencl unit of the local default platform (tests skip
// when the machine has no OpenCL device) and a small rendered panoramic dataset.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <vector>

#include "algorithms/ratslam/params.hpp"
#include "harness/data/dataset.hpp"
#include "harness/model/platform.hpp"
#include "harness/units/unit.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "harness/units/opencl.hpp"
#endif

namespace adequa::ratslam::testing {

#ifdef ADEQUA_HAVE_OPENCL
inline bool have_opencl_device() { return !ocl::list_devices().empty(); }
#else
inline bool have_opencl_device() { return false; }
#endif

#define REQUIRE_OPENCL_DEVICE() \
  if (!::adequa::ratslam::testing::have_opencl_device()) GTEST_SKIP() << "no OpenCL device on this machine (POCL or a GPU driver)"

#ifdef ADEQUA_HAVE_OPENCL
// The units of the local default platform and its opencl unit (`u`); skips without a device.
struct OpenClUnitFixture : ::testing::Test {
  std::vector<std::unique_ptr<Unit>> units;
  ::adequa::ocl::OpenClUnit* u = nullptr;
  void SetUp() override {
    REQUIRE_OPENCL_DEVICE();
    units = UnitRegistry::instance().make_units(Platform::local_default(true));
    for (auto& x : units)
      if (x->kind() == "opencl") u = dynamic_cast<::adequa::ocl::OpenClUnit*>(x.get());
    ASSERT_NE(u, nullptr);
  }
};
#endif

// 180 frames of 240×50 grey panoramas over two laps of an 18 m route (adequa dataset synth's
// renderer), generated once per process into a temporary folder.
std::shared_ptr<const Dataset> small_panoramic_dataset();

// The new_college preset scaled to the small dataset (fewer relaxation loops, same matching).
Config small_config(const json& extra = json::object());

}  // namespace adequa::ratslam::testing
