// RatSLAM presets (algorithms/ratslam/params.hpp: config_from_json, check_image_size) on
// arbitrary JSON, then the round trip through config_to_json. The image size the preset is
// checked against comes from the input's length so that both outcomes are reached.
#include "algorithms/ratslam/params.hpp"
#include "fuzz/fuzz_common.hpp"

ADEQUA_FUZZ_TARGET({
  adequa::ratslam::Config c = adequa::ratslam::config_from_json(adequa::parse_json(text, "fuzz.json"), "fuzz.json");
  adequa::json back = adequa::ratslam::config_to_json(c);
  (void)adequa::ratslam::config_from_json(back, "round-trip");
  int w = 64 + static_cast<int>(text.size() % 1024);
  int h = 32 + static_cast<int>((text.size() / 7) % 512);
  adequa::ratslam::check_image_size(c, w, h, "fuzz image");
})
