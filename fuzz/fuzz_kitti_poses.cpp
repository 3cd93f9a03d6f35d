// KITTI poses (harness/data/io.hpp: read_kitti_poses) on arbitrary bytes, then written back.
#include "fuzz/fuzz_common.hpp"
#include "harness/data/io.hpp"

ADEQUA_FUZZ_TARGET({
  for (const auto& p : adequa::read_kitti_poses(adequa::fuzz::input_file("poses.txt", text))) (void)adequa::format_kitti_pose(p);
})
