// The opencl BlockImpls of RatSLAM (opencl_blocks.hpp): ports in device memory, the engines of
// device_blocks.hpp, the same messages and frame order as the cpu blocks (blocks.cpp).
#include "algorithms/ratslam/opencl/opencl_blocks.hpp"

#include "harness/util/error.hpp"

#ifdef ADEQUA_HAVE_OPENCL
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <optional>
#include <vector>

#include "algorithms/ratslam/messages.hpp"
#include "algorithms/ratslam/opencl/device_blocks.hpp"
#endif

namespace adequa::ratslam {

#ifdef ADEQUA_HAVE_OPENCL
namespace {
using namespace opencl;
using adequa::ocl::mem;

OpenClUnit& cl_unit(BlockContext& ctx) {
  auto* u = dynamic_cast<OpenClUnit*>(&ctx.unit());
  if (!u) throw std::logic_error("ratslam opencl block " + ctx.spec().id + " on a unit of kind " + ctx.unit().kind());
  return *u;
}

// Enqueues the read of a one-message input port into v (valid once the queue is finished).
template <class T>
void read_input_later(OpenClUnit& u, BlockContext& ctx, const char* port, T& v) {
  const Buffer& b = ctx.input(port);
  if (b.bytes < sizeof(T)) throw std::logic_error("ratslam opencl block " + ctx.spec().id + ": input " + port + " is empty");
  read_later(u, mem(b), 0, sizeof v, &v);
}

// Warm-up: a throw-away engine on the same unit runs each kernel once (the unit caches the
// programs and kernels, and runtimes such as POCL finish compiling a kernel at its first launch).
void warm_local_view(OpenClUnit& u, const Config& c) {
  LocalViewDevice lv(u, c.lv, c.behaviour);
  const int w = std::max(c.image_width, c.lv.crop_x_max), h = std::max(c.image_height, c.lv.crop_y_max);
  std::vector<std::byte> img(sizeof(ImageHeader) + std::size_t(w) * h, std::byte{0});
  ImageHeader hd{w, h, 0, 0};
  std::memcpy(img.data(), &hd, sizeof hd);
  for (std::size_t i = sizeof hd; i < img.size(); ++i) img[i] = std::byte((i * 37) & 0xff);
  DeviceArray image, match;
  image.reserve(u, img.size());
  match.reserve(u, sizeof(ViewMatchMsg));
  write_bytes(u, image.mem(), 0, img.size(), img.data());
  lv.process(image.mem(), match.mem());  // learns
  lv.process(image.mem(), match.mem());  // compares
}
void warm_view_cells(OpenClUnit& u, const Config& c) {
  ViewCellsDevice vc(u, c.pc, c.behaviour);
  DeviceArray match, inject;
  match.reserve(u, sizeof(ViewMatchMsg));
  inject.reserve(u, sizeof(InjectMsg));
  vc.process(match.mem(), nullptr, inject.mem());
  vc.process(match.mem(), nullptr, inject.mem());
}
void warm_pose_cells(OpenClUnit& u, const Config& c) {
  PoseCellsDevice pc(u, c.pc, c.behaviour);
  DeviceArray inject;
  inject.reserve(u, sizeof(InjectMsg));
  pc.enqueue_inject(inject.mem());
  pc.step(0.5 * c.pc.cell_x_size, 0.1);
}
void warm_map(OpenClUnit& u, const Config& c) {
  MapDevice m(u, c.em, c.behaviour);
  m.load({Experience{0, 0, 0, 0, 0}, Experience{1, 0, 0.1, 1, 1}}, {Link{0, 1, 1.0, 0.0, 0.0, 1.0}});
  m.enqueue_relax();
  m.read_nodes();
}

void warm_map_update(OpenClUnit& u, const Config& c) {
  MapUpdateDevice m(u, c.em, c.behaviour);
  DeviceArray odom, acc, pose, nodes, links, nav;
  const OdomMsg od{1.0, 0.1, 0.1, 1, 0};
  const Experience ex[3] = {{0, 0, 0, 0, 0}, {1, 0, 0, 1, 1}, {2, 0, 0, 2, 2}};
  const Link ln[2] = {{0, 1, 1.0, 0.0, 0.0, 1.0}, {1, 2, 1.0, 0.0, 0.0, 1.0}};
  odom.reserve(u, sizeof od);
  acc.reserve(u, sizeof(AccumulatedMsg));
  pose.reserve(u, sizeof(PoseMsg));
  nodes.reserve(u, sizeof ex);
  links.reserve(u, sizeof ln);
  nav.reserve(u, sizeof(NavMsg));
  write_bytes(u, odom.mem(), 0, sizeof od, &od);
  write_bytes(u, nodes.mem(), 0, sizeof ex, ex);
  write_bytes(u, links.mem(), 0, sizeof ln, ln);
  m.enqueue_integrate(odom.mem(), nullptr, acc.mem(), pose.mem());
  m.nearest(nodes.mem(), 3, 1);
  m.update_graph(links.mem(), 2, 3);
  m.shortest_paths(0);
  m.set_single_group_limit(0);  // the multi-launch search's kernels too
  m.shortest_paths(0);
  m.enqueue_waypoint(nodes.mem(), 3, 3, 2, 0, nav.mem());
  adequa::ocl::check(clFinish(u.queue()), "clFinish");
}

class LocalViewOpenCl final : public BlockImpl {
 public:
  explicit LocalViewOpenCl(const Config& c) : c_(c) {}
  void prepare(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    warm_local_view(u, c_);
    dev_ = std::make_unique<LocalViewDevice>(u, c_.lv, c_.behaviour);
    u.finish_and_collect_ns();  // the warm-up's events are not frame time
  }
  void process(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    const Buffer& im = ctx.input("image");
    if (im.bytes < sizeof(ImageHeader)) throw std::logic_error("ratslam: image port without a header");
    dev_->process(mem(im), mem(ctx.output("match", sizeof(ViewMatchMsg))));
    ctx.report_device_ns(u.finish_and_collect_ns());
  }

 private:
  Config c_;
  std::unique_ptr<LocalViewDevice> dev_;
};

class ViewCellsOpenCl final : public BlockImpl {
 public:
  explicit ViewCellsOpenCl(const Config& c) : c_(c) {}
  void prepare(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    warm_view_cells(u, c_);
    dev_ = std::make_unique<ViewCellsDevice>(u, c_.pc, c_.behaviour);
    u.finish_and_collect_ns();
  }
  void process(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    const Buffer& m = ctx.input("match");
    if (m.bytes < sizeof(ViewMatchMsg)) throw std::logic_error("FB2: no view match");
    const Buffer& centre = ctx.input("centre");  // empty on frame 0 (delay edge)
    dev_->process(mem(m), centre.bytes >= sizeof(CentreMsg) ? mem(centre) : nullptr, mem(ctx.output("inject", sizeof(InjectMsg))));
    ctx.report_device_ns(u.finish_and_collect_ns());
  }

 private:
  Config c_;
  std::unique_ptr<ViewCellsDevice> dev_;
};

class PoseCellsOpenCl final : public BlockImpl {
 public:
  explicit PoseCellsOpenCl(const Config& c) : c_(c), dec_(c.pc, c.behaviour) {}
  void prepare(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    warm_pose_cells(u, c_);
    dev_ = std::make_unique<PoseCellsDevice>(u, c_.pc, c_.behaviour);
    u.finish_and_collect_ns();
  }
  void process(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    // The host needs the odometry for the launch parameters and the view event for the decision
    // (one round trip for both).
    InjectMsg in;
    OdomMsg od;
    read_input_later(u, ctx, "inject", in);
    read_input_later(u, ctx, "odom", od);
    adequa::ocl::check(clFinish(u.queue()), "clFinish");
    // §1: the view template first, then the odometry step, then the action decision.
    dev_->enqueue_inject(mem(ctx.input("inject")));
    vt_update_ = true;
    if (od.valid) {
      dev_->step(od.v * od.dt, od.omega * od.dt);
      odo_update_ = true;
    }
    ActionResult a;
    a.src = a.dst = dec_.current();
    if (vt_update_ && odo_update_) {
      a = dec_.decide(dev_->centre(), in.vt, in.prev_vt, in.vt_count, in.vt_delta_pc_th);
      vt_update_ = odo_update_ = false;
    }
    const PoseCellCentre& c = dev_->centre();
    centre_ = CentreMsg{c.x, c.y, c.th};
    action_ = ActionMsg{std::uint32_t(a.action), a.src, a.dst, a.vt, a.rel_rad};
    write_later(u, mem(ctx.output("centre", sizeof centre_)), 0, sizeof centre_, &centre_);
    write_later(u, mem(ctx.output("action", sizeof action_)), 0, sizeof action_, &action_);
    ctx.report_device_ns(u.finish_and_collect_ns());  // waits: the writes are done
  }

 private:
  Config c_;
  std::unique_ptr<PoseCellsDevice> dev_;
  ExperienceDecider dec_;
  bool vt_update_ = false, odo_update_ = false;
  CentreMsg centre_;  // host side of the outputs while they are written
  ActionMsg action_;
};

// FB4 (ratslam.md §4.1, §4.5) with the device parts of MapUpdateDevice; the goal list and its
// bookkeeping stay on the host, in GoalPlanner::update's order, so the counters, the waypoint
// and the plan's timeout are the cpu block's (the timeout is summed from the same link times along
// the same path, and the host keeps the same clock: the sum of the valid steps' dt).
class MapUpdateOpenCl final : public BlockImpl {
 public:
  explicit MapUpdateOpenCl(const Config& c) : c_(c), goal_every_(c.em.goal_every_frames) {}
  void prepare(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    warm_map_update(u, c_);
    dev_ = std::make_unique<MapUpdateDevice>(u, c_.em, c_.behaviour);
    nav_buf_.reserve(u, sizeof(NavMsg));
    write_nav(u);
    u.finish_and_collect_ns();
  }
  void process(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    const Buffer& odom = ctx.input("odom");
    const Buffer& state = ctx.input("state");  // the delay-1 inputs are empty on frame 0
    const Buffer& nodes = ctx.input("map_nodes");
    const Buffer& links = ctx.input("map_links");
    const bool has_state = state.bytes >= sizeof(MapStateMsg);
    OdomMsg od;
    MapStateMsg st;
    read_input_later(u, ctx, "odom", od);
    if (has_state) read_input_later(u, ctx, "state", st);
    dev_->enqueue_integrate(mem(odom), has_state ? mem(state) : nullptr, mem(ctx.output("acc", sizeof(AccumulatedMsg))),
                            mem(ctx.output("pose", sizeof(PoseMsg))));
    adequa::ocl::check(clFinish(u.queue()), "clFinish");
    if (od.valid) {
      now_ += od.dt;  // OdometryAccumulator::time()
      Map m{nodes.bytes ? mem(nodes) : nullptr, nodes.bytes / sizeof(Experience), links.bytes ? mem(links) : nullptr,
            links.bytes / sizeof(Link), has_state ? st.current : 0u};
      // Goals: every K frames, one at an experience created earlier (half-way through the map).
      if (goal_every_ > 0 && ctx.frame() > 0 && ctx.frame() % goal_every_ == 0 && m.n > 0) add_goal(u, m, std::uint32_t(m.n / 2));
      if (!queue_.goals.empty()) update(u, m);
    }
    adequa::ocl::check(clEnqueueCopyBuffer(u.queue(), nav_buf_.mem(), mem(ctx.output("nav", sizeof(NavMsg))), 0, 0, sizeof(NavMsg), 0,
                                           nullptr, nullptr),
                       "clEnqueueCopyBuffer");
    ctx.report_device_ns(u.finish_and_collect_ns());
  }

 private:
  struct Map {
    cl_mem nodes;
    std::size_t n;
    cl_mem links;
    std::size_t nl;
    std::uint32_t current;
  };
  // GoalPlanner::add_goal at the pose of node `target`.
  void add_goal(OpenClUnit&, const Map& m, std::uint32_t target) {
    if (queue_.goals.size() >= GoalPlanner::kMaxGoals) return;  // rejected (not in the NavMsg)
    const std::int64_t best = dev_->nearest(m.nodes, m.n, target);
    if (best < 0) return;
    queue_.goals.push_back(std::uint32_t(best));
    ++nav_.goals_set;
  }
  // GoalPlanner::update: the same steps in the same order.
  void update(OpenClUnit& u, const Map& m) {
    nav_.goal = nav_.waypoint = -1;
    nav_.subgoal_distance = nav_.subgoal_bearing = 0;
    if (m.n == 0 || m.current >= m.n) return write_nav(u);
    Experience cur, first;
    read_later(u, m.nodes, std::size_t(m.current) * sizeof(Experience), sizeof cur, &cur);
    read_later(u, m.nodes, std::size_t(queue_.goals.front()) * sizeof(Experience), sizeof first, &first);
    adequa::ocl::check(clFinish(u.queue()), "clFinish");
    const std::int64_t active =
        queue_.advance(std::hypot(first.x - cur.x, first.y - cur.y) < GoalPlanner::kGoalRadius, now_, nav_, [&](std::uint32_t goal) {
          dev_->update_graph(m.links, m.nl, m.n);
          dev_->shortest_paths(m.current);
          plan_nodes_ = m.n;
          return dev_->read_distance(goal);
        });
    if (active < 0) return write_nav(u);
    nav_.goal = active;
    write_nav(u);  // the host's fields; the kernel then writes the waypoint's
    dev_->enqueue_waypoint(m.nodes, m.n, plan_nodes_, std::uint32_t(active), m.current, nav_buf_.mem());
  }
  void write_nav(OpenClUnit& u) {
    msg_ = NavMsg{nav_.goal, nav_.waypoint, nav_.subgoal_distance, nav_.subgoal_bearing, nav_.goals_set, nav_.reached, nav_.timed_out,
                  nav_.unreachable};
    write_later(u, nav_buf_.mem(), 0, sizeof msg_, &msg_);
  }

  Config c_;
  int goal_every_;
  std::unique_ptr<MapUpdateDevice> dev_;
  double now_ = 0;
  GoalQueue queue_;  // GoalPlanner's bookkeeping; the paths come from the device
  std::size_t plan_nodes_ = 0;  // nodes of the last plan's predecessor array
  NavigationState nav_;
  DeviceArray nav_buf_;  // the NavMsg between frames (the waypoint kernel writes into it)
  NavMsg msg_;           // host side of nav_buf_ while it is written
};

class MapOpenCl final : public BlockImpl {
 public:
  explicit MapOpenCl(const Config& c) : c_(c) {}
  void prepare(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    warm_map(u, c_);
    dev_ = std::make_unique<MapDevice>(u, c_.em, c_.behaviour);
    u.finish_and_collect_ns();
  }
  void process(BlockContext& ctx) override {
    OpenClUnit& u = cl_unit(ctx);
    ActionMsg am;
    AccumulatedMsg ac;
    read_input_later(u, ctx, "action", am);
    read_input_later(u, ctx, "acc", ac);
    adequa::ocl::check(clFinish(u.queue()), "clFinish");
    const ExperienceMap& m = dev_->structure();
    const std::uint64_t closures = m.loop_closures();
    ActionResult a{Action(am.action), am.src, am.dst, am.vt, am.rel_rad};
    AccumulatorReset r = dev_->process(a, Accumulated{ac.dx, ac.dy, ac.phi, ac.tau}, ctx.frame());
    MapStateMsg s;
    s.current = m.current();
    s.experiences = std::uint32_t(m.experiences().size());
    s.links = std::uint32_t(m.links().size());
    s.action = am.action;
    s.src = am.src;
    s.dst = am.dst;
    s.reset = r.reset;
    s.reset_time = r.reset_time;
    s.reset_phi = r.phi;
    s.loop_closures = m.loop_closures();
    s.closure = s.loop_closures != closures;
    state_ = s;
    Buffer& st = ctx.output("state", sizeof s);
    write_later(u, mem(st), 0, sizeof state_, &state_);
    // The current node's relaxed pose, the node and link arrays: device-to-device copies.
    static_assert(offsetof(MapStateMsg, y) == offsetof(MapStateMsg, x) + 8 && offsetof(MapStateMsg, th) == offsetof(MapStateMsg, x) + 16);
    static_assert(offsetof(Experience, x) == 0 && offsetof(Experience, y) == 8 && offsetof(Experience, th) == 16);
    const std::size_t nn = m.experiences().size(), nl = m.links().size();
    if (nn)
      adequa::ocl::check(clEnqueueCopyBuffer(u.queue(), dev_->nodes(), mem(st), std::size_t(s.current) * sizeof(Experience),
                                             offsetof(MapStateMsg, x), 3 * sizeof(double), 0, nullptr, nullptr),
                         "clEnqueueCopyBuffer");
    Buffer& nb = ctx.output("map_nodes", nn * sizeof(Experience));
    if (nn)
      adequa::ocl::check(clEnqueueCopyBuffer(u.queue(), dev_->nodes(), mem(nb), 0, 0, nn * sizeof(Experience), 0, nullptr, nullptr),
                         "clEnqueueCopyBuffer");
    Buffer& lb = ctx.output("map_links", nl * sizeof(Link));
    if (nl)
      adequa::ocl::check(clEnqueueCopyBuffer(u.queue(), dev_->links(), mem(lb), 0, 0, nl * sizeof(Link), 0, nullptr, nullptr),
                         "clEnqueueCopyBuffer");
    ctx.report_device_ns(u.finish_and_collect_ns());
  }

 private:
  Config c_;
  std::unique_ptr<MapDevice> dev_;
  MapStateMsg state_;  // host side of the state output while it is written
};
}  // namespace

bool has_opencl_block(const std::string& id) { return id == "FB1" || id == "FB2" || id == "FB3" || id == "FB4" || id == "FB5"; }

std::unique_ptr<BlockImpl> make_opencl_block(const std::string& id, const Config& c) {
  if (id == "FB1") return std::make_unique<LocalViewOpenCl>(c);
  if (id == "FB2") return std::make_unique<ViewCellsOpenCl>(c);
  if (id == "FB3") return std::make_unique<PoseCellsOpenCl>(c);
  if (id == "FB4") return std::make_unique<MapUpdateOpenCl>(c);
  if (id == "FB5") return std::make_unique<MapOpenCl>(c);
  throw InputError("mapping: " + id, "unit kind \"opencl\"", "cpu (only FB1 ... FB5 have opencl implementations)");
}

#else

bool has_opencl_block(const std::string&) { return false; }
std::unique_ptr<BlockImpl> make_opencl_block(const std::string& id, const Config&) {
  throw InputError("mapping: " + id, "unit kind \"opencl\"", "cpu: this build has no OpenCL (ADEQUA_OPENCL=OFF)");
}

#endif

}  // namespace adequa::ratslam
