#pragma once
// The device kernels of RatSLAM's opencl blocks, as plain-C source text (see kernels_common.hpp
// for the macro prelude and what "plain C" means here). Sizes that fix local-memory arrays are
// build-time defines, listed above each program; one program is built per configuration and
// cached by the unit.
namespace adequa::ratslam::ocl_kernels {

// FB1, the local view (ratslam.md §2). Defines: TX, TY (template size), PANO (0/1), NSHIFT (number
// of column shifts), STEP (vt_step_match), SHIFT (vt_shift_match), CW (compared width: TX or
// TX − 2·SHIFT), WG_CMP (work-group size of lv_compare, a power of two), WG_ONE (of the
// single-group kernels, a power of two).
extern const char* const kLocalView;
// FB2, the view-cell records (§3.3). No defines.
extern const char* const kViewCells;
// FB3, the pose-cell network (§3.4). Defines: N, NT (grid), WG_ONE (power of two).
extern const char* const kPoseCells;
// wrap_pi (double), as experience_map.cpp: prepended to the kRelax and kMapUpdate programs (not
// to the prelude: it needs double precision, which the other programs do not).
extern const char* const kWrapPi;
// FB5's parallel relaxation (the flagged Jacobi variant of §4.3). No defines.
extern const char* const kRelax;
// FB4, the experience-map update (§4.1, §4.5): odometry integration, the nearest node of a goal,
// shortest paths over the map (Bellman–Ford, double-buffered), the waypoint. Defines: the byte
// offsets ODO_V, ODO_W, ODO_DT, ODO_VALID (OdomMsg), ST_RESET, ST_RESET_TIME, ST_PHI (MapStateMsg),
// NAV_WAYPOINT, NAV_DIST, NAV_BEARING (NavMsg); RADIUS, WAYPOINT_RADIUS (GoalPlanner's, metres);
// WG_ONE, WG_STEP (work-group sizes, powers of two).
extern const char* const kMapUpdate;

}  // namespace adequa::ratslam::ocl_kernels
