#pragma once
// RatSLAM parameters (ratslam.md §6): one struct per module, filled from a preset JSON file
// ("format": "adequa.ratslam-preset/1") whose keys are the reference's configuration names.
// Every key is required and checked: an unknown key, a wrong type (a fractional kernel size) or
// an impossible value is an InputError naming the key; nothing is silently defaulted.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa::ratslam {

// The two behaviours (issue 4 §3). Compat reproduces the reference's observable quirks
// (ratslam.md §8); Fixed repairs them. Each quirk is a named switch so tests and the README can
// point at one item.
struct Behaviour {
  bool compat = false;  // --compat openratslam
  bool stale_rotation() const { return compat; }         // §8.3: vt_delta_pc_th kept from the last injection
  bool newest_wrap() const { return compat; }            // §8.4: unsigned N_vt − 10 wraps below 10 templates
  bool truncate_injection() const { return compat; }     // §8.5: truncation, centre == N dropped
  bool cumulative_link_time() const { return compat; }   // §8.9: τ never reset
  bool first_set_returns() const { return compat; }      // §8.10: first experience's motion counted twice
  bool relax_on_action_only() const { return compat; }   // §8.21: relaxation only on action frames
  bool flat_patch_is_one() const { return compat; }      // §8.14: flat patch (std 0) → NaN → 1.0
  bool single_step_translation() const { return compat; }// §8.8: v_c > 1 cell per step under-counts
  // §8.7 (FB3 step 5): the wrap of the translated layer drops the two one-axis contributions that
  // cross one edge into the corner cell the motion points away from (the rotated layer's (0, 0)).
  bool corner_leak() const { return compat; }
  // §2.3: rel = +2π·o/X, right for panoramas whose columns run counter-clockwise; the project's
  // panoramas (the renderer's, like camera images) run clockwise, for which the fix is rel = −2π·o/X.
  bool ccw_panorama_heading() const { return compat; }
};

struct LocalViewParams {
  int crop_x_min = 0, crop_x_max = -1, crop_y_min = 0, crop_y_max = -1;  // max −1: full size
  int template_x = 60, template_y = 10;
  bool panoramic = false;
  int shift_match = 25, step_match = 5;
  double match_threshold = 0.03;
  double global_normalisation = 0;     // vt_normalisation (0 = off)
  int patch_normalise = 0;             // vt_patch_normalise radius p (0 = off)
  double min_patch_std = 0;            // vt_min_patch_normalisation_std
};

struct PoseCellParams {
  int dim_xy = 21, dim_th = 36;
  int w_e_dim = 7, w_i_dim = 5;
  int w_e_var = 1, w_i_var = 2;        // standard deviations, integers in the reference (§8.16)
  double global_inhib = 2e-5;
  double vt_inject_energy = 0.15;
  double vt_active_decay = 1.0;
  double vt_restore = 0.05;
  double cell_x_size = 1.0;            // metres per cell
  double exp_delta_pc_threshold = 2.0;
};

struct ExperienceMapParams {
  double correction = 0.5;
  int loops = 10;
  double initial_em_deg = 90;
  int goal_every_frames = 0;           // 0: no goals; K: every K frames a goal at a visited place
};

struct VisualOdometryParams {
  int trans_x_min = 0, trans_x_max = -1, trans_y_min = 0, trans_y_max = -1;
  int rot_x_min = 0, rot_x_max = -1, rot_y_min = 0, rot_y_max = -1;
  double camera_fov_deg = 50, camera_hz = 10;
  double trans_scaling = 100, trans_max = 20;
  static constexpr int kSearch = 40;   // hard-coded search range (§5)
};

struct Config {
  std::string name, description, source;  // source: the file it was read from
  Behaviour behaviour;
  bool use_visual_odometry = false;       // odometry_source: "vo" (else "dataset")
  int image_width = 600, image_height = 150;  // nominal size (graph byte counts without a dataset)
  LocalViewParams lv;
  PoseCellParams pc;
  ExperienceMapParams em;
  VisualOdometryParams vo;
};

// The names of the presets shipped in algorithms/ratslam/presets/.
std::vector<std::string> preset_names();
// A preset by name ("new_college") or JSON path; `overrides` (an object of preset keys) replaces
// values before validation; compat is "" or "openratslam". InputError naming the key otherwise.
Config load_config(const std::string& preset, const std::string& compat, const json& overrides = json::object());
Config config_from_json(const json& j, const std::string& where);
json config_to_json(const Config& c);  // the preset keys, for provenance in outputs

// Checks the crop against an actual image size (ratslam.md §2.1, §5); InputError naming the key
// when impossible, a warning on stderr when pixels are dropped (§8.17).
void check_image_size(const Config& c, int width, int height, const std::string& where);

// One warning per key and process on stderr (never a silent default).
void warn_once(const std::string& key, const std::string& message);

}  // namespace adequa::ratslam
