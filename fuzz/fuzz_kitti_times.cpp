// KITTI times.txt (harness/data/io.hpp: read_kitti_times) on arbitrary bytes.
#include "fuzz/fuzz_common.hpp"
#include "harness/data/io.hpp"

ADEQUA_FUZZ_TARGET({ (void)adequa::read_kitti_times(adequa::fuzz::input_file("times.txt", text)); })
