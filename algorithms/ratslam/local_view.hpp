#pragma once
// FB1, the local view (ratslam.md §2): a grey image becomes a small normalised view V', which is
// compared with every learnt template over column shifts; the best match below the threshold is
// the current view template, otherwise V' is learnt as a new one.
//
// Layout for the data-parallel and (later) OpenCL versions: the template store is flat float32,
// structure of arrays — all template pixels in one array [n][Y][X] (row-major, x fastest) and the
// template means in another — so template n starts at n·X·Y and a work item per template (or per
// template and shift) reads a contiguous slab. The view is passed duplicated along x ([Y][2X],
// V(x mod X)) so that a circular shift is a contiguous window and needs no modulo in the loop.
#include <cstdint>
#include <limits>
#include <vector>

#include "algorithms/ratslam/params.hpp"
#include "harness/units/thread_pool.hpp"

namespace adequa::ratslam {

struct TemplateStore {
  int X = 0, Y = 0;
  std::vector<float> pixels;  // [n][Y][X]
  std::vector<float> means;   // [n]
  std::vector<float> row_sums;  // [n][Y]: Σ_x T(x, y), for the shift-free lower bound
  std::size_t size() const { return means.size(); }
  const float* data(std::size_t n) const { return pixels.data() + n * std::size_t(X) * Y; }
  void add(const float* view, float mean);
};

struct TemplateMatch {
  std::int64_t id = -1;    // best template, -1 when none was compared
  int offset = 0;          // best column shift
  double error = std::numeric_limits<double>::infinity();  // mean absolute difference per pixel
  double rel_rad = 0;      // panoramic heading of the match (§2.2)
};

struct ViewResult {
  std::uint32_t vt = 0;    // current view template
  bool learnt = false;     // a new template was appended this frame
  double rel_rad = 0;
  double error = 0;
};

// Sum of |a[i] − b[i]| over n floats, in a fixed lane order (4 interleaved partial sums, then
// l0 + l1 + l2 + l3) so every implementation that calls it gives the same bits.
float sad(const float* a, const float* b, int n);

class LocalView {
 public:
  LocalView(const LocalViewParams& p, Behaviour b);
  const LocalViewParams& params() const { return p_; }

  // §2.1: crop, block means of grey/255, global and patch normalisation; view has X·Y floats.
  // Returns the template mean μ of the result.
  double preprocess(const std::uint8_t* grey, int width, int height, std::size_t stride, float* view) const;
  // §2.1 step 5 alone, in place on an X·Y view (exposed for the hand-computed tests).
  void patch_normalise(std::vector<double>& v) const;

  // §2.2: the exact branch-and-bound search over all templates; pool == nullptr runs it on the
  // calling thread, otherwise templates are split across the pool's threads (same result).
  TemplateMatch compare(const float* view, double mean, ThreadPool* pool) const;
  // §2.3: compare, then take the match or learn the view.
  ViewResult process(const float* view, double mean, ThreadPool* pool);

  const TemplateStore& store() const { return store_; }
  TemplateStore& store() { return store_; }

 private:
  // Best match among templates [begin, end), with its own bound (exact for that range).
  void search(const float* vdup, double mean, std::size_t begin, std::size_t end, TemplateMatch& best, float& best_sum) const;

  LocalViewParams p_;
  Behaviour b_;
  TemplateStore store_;  // the block's whole state
};

}  // namespace adequa::ratslam
