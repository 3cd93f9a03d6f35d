// Presets: the three shipped presets load; unknown keys, wrong types, impossible values and
// missing keys are InputErrors naming the key.
#include <gtest/gtest.h>

#include <filesystem>

#include "algorithms/ratslam/params.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"
#include "harness/util/plot.hpp"

namespace adequa::ratslam {
namespace {
namespace fs = std::filesystem;

json preset_json(const std::string& name) {
  return load_json_file(source_dir() / "algorithms" / "ratslam" / "presets" / (name + ".json"));
}

// The InputError message of loading `j`, or "" when it loads.
std::string error_of(const json& j) {
  try {
    config_from_json(j, "p.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RatslamParams, ShippedPresetsLoad) {
  auto names = preset_names();
  ASSERT_EQ(names, (std::vector<std::string>{"irat", "new_college", "st_lucia"}));
  Config nc = load_config("new_college", "");
  EXPECT_TRUE(nc.lv.panoramic);
  EXPECT_EQ(nc.lv.template_x, 60);
  EXPECT_EQ(nc.lv.patch_normalise, 2);
  EXPECT_EQ(nc.pc.dim_xy, 30);
  EXPECT_EQ(nc.em.loops, 100);
  EXPECT_FALSE(nc.behaviour.compat);
  Config sl = load_config("st_lucia", "openratslam");
  EXPECT_TRUE(sl.behaviour.compat);
  EXPECT_TRUE(sl.use_visual_odometry);
  EXPECT_EQ(sl.vo.trans_x_min, 195);
  EXPECT_DOUBLE_EQ(sl.lv.global_normalisation, 0.4);
  Config ir = load_config("irat", "");
  EXPECT_EQ(ir.pc.dim_xy, 11);
  EXPECT_DOUBLE_EQ(ir.pc.cell_x_size, 0.015);
  EXPECT_DOUBLE_EQ(ir.em.initial_em_deg, 140);
  // Round trip: the written keys read back to the same values.
  EXPECT_EQ(config_to_json(config_from_json(config_to_json(nc), "x")), config_to_json(nc));
  // A JSON path works as well as a name.
  EXPECT_EQ(load_config((source_dir() / "algorithms/ratslam/presets/irat.json").string(), "").pc.dim_xy, 11);
}

TEST(RatslamParams, BadPresetsAreRejectedByName) {
  json j = preset_json("new_college");
  j["patch_normalise"] = 2;  // an old key of the reference: unknown
  EXPECT_NE(error_of(j).find("patch_normalise"), std::string::npos) << error_of(j);
  j = preset_json("new_college");
  j["pc_w_e_var"] = 1.5;  // the reference's int kernel σ (§8.16)
  EXPECT_NE(error_of(j).find("pc_w_e_var"), std::string::npos);
  EXPECT_NE(error_of(j).find("integer"), std::string::npos);
  j = preset_json("new_college");
  j["vt_match_threshold"] = "0.05";
  EXPECT_NE(error_of(j).find("vt_match_threshold"), std::string::npos);
  j = preset_json("new_college");
  j["pc_w_e_dim"] = 6;
  EXPECT_NE(error_of(j).find("pc_w_e_dim"), std::string::npos);
  j = preset_json("new_college");
  j["pc_cell_x_size"] = 0;
  EXPECT_NE(error_of(j).find("pc_cell_x_size"), std::string::npos);
  j = preset_json("st_lucia");
  j["vt_shift_match"] = 30;  // 2S >= X in non-panoramic mode
  EXPECT_NE(error_of(j).find("vt_shift_match"), std::string::npos);
  j = preset_json("st_lucia");
  j["image_crop_x_max"] = 30;  // below the minimum 40
  EXPECT_NE(error_of(j).find("image_crop_x_max"), std::string::npos);
  j = preset_json("new_college");
  j.erase("exp_loops");
  EXPECT_NE(error_of(j).find("exp_loops"), std::string::npos);
  j = preset_json("new_college");
  j["odometry_source"] = "wheels";
  EXPECT_NE(error_of(j).find("odometry_source"), std::string::npos);
  j = preset_json("new_college");
  j["format"] = "adequa.preset/1";
  EXPECT_NE(error_of(j).find("format"), std::string::npos);
  j = preset_json("new_college");
  j["exp_correction"] = 1.5;
  EXPECT_NE(error_of(j).find("exp_correction"), std::string::npos);
}

TEST(RatslamParams, OptionsAndImageChecks) {
  EXPECT_THROW(load_config("new_college", "ros"), InputError);
  EXPECT_THROW(load_config("no_such_preset", ""), InputError);
  try {
    load_config("new_college", "", json{{"exp_loop", 3}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exp_loop"), std::string::npos);
  }
  EXPECT_EQ(load_config("new_college", "", json{{"exp_loops", 3}}).em.loops, 3);
  EXPECT_THROW(load_config("new_college", "", json{{"exp_loops", 2.5}}), InputError);
  Config sl = load_config("st_lucia", "");
  EXPECT_NO_THROW(check_image_size(sl, 640, 480, "img"));
  try {
    check_image_size(sl, 500, 480, "img");  // crop x max 600 > width 500
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("image_crop_x_max"), std::string::npos);
  }
  Config nc = load_config("new_college", "");
  EXPECT_THROW(check_image_size(nc, 40, 10, "img"), InputError);  // smaller than the 60-column template
}

}  // namespace
}  // namespace adequa::ratslam
