// KITTI calib.txt (harness/data/io.hpp: read_kitti_calibration) on arbitrary bytes.
#include "fuzz/fuzz_common.hpp"
#include "harness/data/io.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::StereoCalibration c = adequa::read_kitti_calibration(adequa::fuzz::input_file("calib.txt", text));
  (void)adequa::format_kitti_calibration(c);
})
