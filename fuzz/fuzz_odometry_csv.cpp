// The panoramic layout's CSV readers (harness/data/readers.hpp): odometry.csv and
// groundtruth.csv on the same arbitrary bytes.
#include "fuzz/fuzz_common.hpp"
#include "harness/data/readers.hpp"

ADEQUA_FUZZ_TARGET({
  std::vector<double> times;
  std::vector<adequa::Odometry> odo;
  std::vector<adequa::PlanarPoseRow> gt;
  try {
    adequa::read_odometry_csv(adequa::fuzz::input_file("odometry.csv", text), times, odo);
  } catch (const adequa::InputError&) {
  }
  adequa::read_groundtruth_csv(adequa::fuzz::input_file("groundtruth.csv", text), times, gt);
})
