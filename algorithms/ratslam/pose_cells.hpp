#pragma once
// FB2 and FB3, the pose-cell side (ratslam.md §3).
//   ViewCells (FB2): one record per view template — the pose-cell centre where it was learnt and
//     its decay — turning each local-view result into an injection of energy (§3.3).
//   PoseCellNetwork (FB3): the 3-D continuous attractor P[θ][y][x] — excitation, local and global
//     inhibition, normalisation, translational and rotational path integration, packet centre
//     (§3.4).
//   ExperienceDecider (FB3): the per-experience pose-cell records and the action rule (§3.5).
//
// The activity is flat float32, θ-major (index (k·N + j)·N + i), so a θ layer is a contiguous
// N×N slab: every step is written as a function of one layer (or one layer and its θ
// neighbours), and cpu runs the layers in order while cpu_pool runs the same function over the
// layers in parallel — the two give identical bits because no sum crosses a layer except the
// normalising total, which is always added up per layer and then over layers in order.
// The excitation and inhibition kernels are isotropic Gaussians, so the 3-D convolutions are
// done as three 1-D circular passes (D + D + D multiply-adds per cell instead of D³), and rows
// and layers that are entirely zero are skipped (the packet covers a few percent of the cells).
#include <cstdint>
#include <functional>
#include <vector>

#include "algorithms/ratslam/params.hpp"
#include "harness/units/thread_pool.hpp"

namespace adequa::ratslam {

struct PoseCellCentre {
  double x = 0, y = 0, th = 0;  // cell units, [0, N] (§3.4.7)
};

// One odometry step's injection into the network (FB2 → FB3).
struct Injection {
  bool inject = false;
  int x = 0, y = 0, th = 0;  // target cell
  double energy = 0;
};

class ViewCells {
 public:
  ViewCells(const PoseCellParams& p, Behaviour b);
  struct Result {
    Injection injection;
    std::uint32_t vt = 0, prev_vt = 0;
    double vt_delta_pc_th = 0;  // cells; the heading correction used by the action rule
  };
  // §3.3 with the centre of the packet before this frame's odometry step.
  Result on_view_template(std::uint32_t vt, double rel_rad, const PoseCellCentre& centre);
  // §3.3 energy of a record at decay d: E = E_max · (30 − exp(1.2·d)) / 30.
  double energy(double decay) const;
  std::size_t size() const { return decay_.size(); }
  double decay(std::size_t v) const { return decay_[v]; }

 private:
  PoseCellParams p_;
  Behaviour b_;
  // State: records as structure of arrays.
  std::vector<double> x_, y_, th_, decay_;
  std::uint32_t current_vt_ = 0, prev_vt_ = 0;
  double vt_delta_pc_th_ = 0;  // never set before the first injection (the reference leaves it uninitialised)
};

// §8.7: the cell (j·N + i) of an N×N layer whose one-axis wrap contributions the reference drops,
// for a layer turned by q quarter turns in step 5 (the rotated layer's (0, 0)).
int leak_corner(int q, int N);

class PoseCellNetwork {
 public:
  PoseCellNetwork(const PoseCellParams& p, Behaviour b);
  int N() const { return p_.dim_xy; }
  int NT() const { return p_.dim_th; }
  std::size_t cells() const { return activity_.size(); }
  std::size_t index(int i, int j, int k) const { return (std::size_t(k) * p_.dim_xy + j) * p_.dim_xy + i; }
  const std::vector<float>& activity() const { return activity_; }
  std::vector<float>& activity() { return activity_; }
  const PoseCellCentre& centre() const { return centre_; }

  // Adds energy to one cell; out-of-range indices are dropped (§3.3).
  void inject(const Injection& in);
  // §3.4 steps 1–7 with v [m] and ω [rad] already multiplied by dt. pool: layers in parallel.
  void step(double v, double omega, ThreadPool* pool);

  // The parts of step, public for tests and benchmarks.
  void attractor(ThreadPool* pool);                         // steps 1–4
  void translate(double v, ThreadPool* pool);               // step 5
  void rotate(double omega, ThreadPool* pool);              // step 6
  void find_centre(ThreadPool* pool);                       // step 7
  const std::vector<float>& kernel_e() const { return w_e_; }
  const std::vector<float>& kernel_i() const { return w_i_; }

 private:
  void for_layers(ThreadPool* pool, const std::function<void(int)>& fn);
  // Circular 1-D convolutions of one layer along x then y (in → out), skipping zero rows.
  void conv_xy(const float* in, float* out, const std::vector<float>& w, float* rowtmp) const;
  // corner: the cell index (j·N + i) whose one-axis wrap contributions are dropped (§8.7, compat),
  // or −1 for none.
  void translate_layer(float* layer, float* tmp, double di, double dj, int corner = -1) const;

  PoseCellParams p_;
  Behaviour b_;
  // State.
  std::vector<float> activity_;
  PoseCellCentre centre_;
  // Scratch (same size as the activity) and per-layer flags and sums.
  std::vector<float> a_, b2_, c_;
  std::vector<float> w_e_, w_i_;  // normalised 1-D kernels (the 3-D kernel is their product)
  std::vector<unsigned char> nonzero_;
  std::vector<double> layer_sum_;
  std::vector<float> layer_max_;
  std::vector<std::size_t> layer_arg_;
};

// The per-experience pose-cell records and the action of §3.5.
enum class Action : std::uint32_t { None = 0, CreateNode = 1, CreateEdge = 2, SetNode = 3 };

struct ActionResult {
  Action action = Action::None;
  std::uint32_t src = 0, dst = 0;
  std::uint32_t vt = 0;  // the view template of the frame (stored with a new experience)
  double rel_rad = 0;
};

class ExperienceDecider {
 public:
  ExperienceDecider(const PoseCellParams& p, Behaviour b);
  // Called once per frame on which both a view template and an odometry step came in.
  ActionResult decide(const PoseCellCentre& c, std::uint32_t vt, std::uint32_t prev_vt, std::uint32_t vt_count,
                      double vt_delta_pc_th);
  std::size_t experiences() const { return ex_.size(); }
  std::uint32_t current() const { return current_; }
  double distance(const PoseCellCentre& c, std::size_t e, double vt_delta_pc_th) const;

 private:
  struct Exp {
    double x, y, th;
    std::uint32_t vt;
  };
  std::uint32_t create(const PoseCellCentre& c, std::uint32_t vt);
  PoseCellParams p_;
  Behaviour b_;
  std::vector<Exp> ex_;
  std::vector<std::vector<std::uint32_t>> vt_exps_;  // view template → its experiences
  std::uint32_t current_ = 0;
};

}  // namespace adequa::ratslam
