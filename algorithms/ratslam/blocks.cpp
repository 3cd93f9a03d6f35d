#include "algorithms/ratslam/blocks.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>

#include "algorithms/ratslam/opencl/opencl_blocks.hpp"
#include "harness/util/error.hpp"

namespace adequa::ratslam {

namespace {

// Nominal map size for the declared bytes of the map snapshot edges (the actual size grows with
// the run; the executor records what is really copied).
constexpr std::uint64_t kNominalExperiences = 500;

template <class T>
const T* read_one(BlockContext& ctx, const char* port) {
  auto s = ctx.input_as<T>(port);
  return s.empty() ? nullptr : &s[0];
}
template <class T>
void write_one(BlockContext& ctx, const char* port, const T& v) {
  ctx.write_output<T>(port, std::span<const T>(&v, 1));
}

struct Image {
  const ImageHeader* header = nullptr;
  const std::uint8_t* pixels = nullptr;
};
Image read_image(BlockContext& ctx) {
  const Buffer& b = ctx.input("image");
  if (b.bytes < sizeof(ImageHeader)) throw std::logic_error("ratslam: image port without a header");
  Image im;
  im.header = reinterpret_cast<const ImageHeader*>(b.host.data());
  im.pixels = reinterpret_cast<const std::uint8_t*>(b.host.data()) + sizeof(ImageHeader);
  if (b.bytes < sizeof(ImageHeader) + std::size_t(im.header->width) * im.header->height)
    throw std::logic_error("ratslam: image port shorter than its header says");
  return im;
}

// ---------------------------------------------------------------------------------------------

class SourceBlock final : public BlockImpl {
 public:
  SourceBlock(std::shared_ptr<const Dataset> ds, const Config& c) : ds_(std::move(ds)), vo_(c.use_visual_odometry) {}
  void process(BlockContext& ctx) override {
    if (!ds_) throw InputError("--dataset", "no dataset", "a panoramic dataset folder for algorithm ratslam");
    const std::int64_t i = ctx.frame();
    if (i < 0 || std::size_t(i) >= ds_->size())
      throw InputError(ds_->path(), fmt::format("frame {} requested", i), fmt::format("a frame below {}", ds_->size()));
    Frame f = ds_->frame(std::size_t(i));
    const cv::Mat& m = f.left;
    const std::string where = fmt::format("{}: frame {}", ds_->path(), i);
    if (m.empty() || m.depth() != CV_8U || (m.channels() != 1 && m.channels() != 3))
      throw InputError(where, "an empty or non-8-bit image", "an 8-bit grey (or BGR) image");
    if (width_ == 0) {
      width_ = m.cols;
      height_ = m.rows;
    } else if (m.cols != width_ || m.rows != height_) {
      throw InputError(where, fmt::format("image of {}x{}", m.cols, m.rows),
                       fmt::format("the size of frame 0 ({}x{}): images must not change size", width_, height_));
    }
    Buffer& out = ctx.output("image", sizeof(ImageHeader) + std::size_t(width_) * height_);
    ImageHeader h{width_, height_, i, f.timestamp};
    std::memcpy(out.host.data(), &h, sizeof h);
    auto* px = reinterpret_cast<std::uint8_t*>(out.host.data()) + sizeof h;
    for (int y = 0; y < height_; ++y) {
      std::uint8_t* dst = px + std::size_t(y) * width_;
      if (m.channels() == 1) {
        std::memcpy(dst, m.ptr<std::uint8_t>(y), std::size_t(width_));
      } else {  // colour: the channel mean (§2.1 reads (R+G+B)/3), rounded to 8 bits
        const std::uint8_t* s = m.ptr<std::uint8_t>(y);
        for (int x = 0; x < width_; ++x) dst[x] = std::uint8_t((unsigned(s[3 * x]) + s[3 * x + 1] + s[3 * x + 2] + 1) / 3);
      }
    }
    if (!vo_) {
      if (!f.odometry)
        throw InputError(ds_->path() + ": odometry.csv", fmt::format("no odometry for frame {}", i), "one row per frame");
      OdomMsg o;
      o.v = f.odometry->v;
      o.omega = f.odometry->omega;
      if (has_prev_) {
        o.dt = f.timestamp - prev_time_;
        if (!(o.dt > 0))
          throw InputError(where, fmt::format("time {} after {}", f.timestamp, prev_time_), "increasing time stamps");
        o.valid = 1;
      }
      write_one(ctx, "odom", o);
    }
    has_prev_ = true;
    prev_time_ = f.timestamp;
    TruthMsg t;
    t.time = f.timestamp;
    if (f.ground_truth) {
      const auto& T = *f.ground_truth;
      t.x = T(0, 3);
      t.y = T(1, 3);
      t.yaw = std::atan2(T(1, 0), T(0, 0));
      t.valid = 1;
    }
    write_one(ctx, "truth", t);
  }

 private:
  std::shared_ptr<const Dataset> ds_;
  bool vo_;
  int width_ = 0, height_ = 0;
  bool has_prev_ = false;
  double prev_time_ = 0;
};

class VisualOdometryBlock final : public BlockImpl {
 public:
  explicit VisualOdometryBlock(const Config& c) : vo_(c.vo, c.behaviour) {}
  void process(BlockContext& ctx) override {
    Image im = read_image(ctx);
    VisualOdometry::Output r = vo_.process(im.pixels, im.header->width, im.header->height, std::size_t(im.header->width));
    OdomMsg o;
    o.v = r.v;
    o.omega = r.omega;
    if (has_prev_ && r.valid) {
      o.dt = im.header->time - prev_time_;
      o.valid = o.dt > 0;
    }
    has_prev_ = true;
    prev_time_ = im.header->time;
    write_one(ctx, "odom", o);
  }

 private:
  VisualOdometry vo_;
  bool has_prev_ = false;
  double prev_time_ = 0;
};

class LocalViewBlock final : public BlockImpl {
 public:
  explicit LocalViewBlock(const Config& c) : lv_(c.lv, c.behaviour), view_(std::size_t(c.lv.template_x) * c.lv.template_y) {}
  void process(BlockContext& ctx) override {
    Image im = read_image(ctx);
    const double mean = lv_.preprocess(im.pixels, im.header->width, im.header->height, std::size_t(im.header->width), view_.data());
    ViewResult r = lv_.process(view_.data(), mean, ctx.pool());
    ViewMatchMsg m;
    m.vt = r.vt;
    m.learnt = r.learnt;
    m.templates = std::uint32_t(lv_.store().size());
    m.rel_rad = r.rel_rad;
    m.error = std::isfinite(r.error) ? r.error : -1;
    write_one(ctx, "match", m);
  }

 private:
  LocalView lv_;
  std::vector<float> view_;
};

class ViewCellsBlock final : public BlockImpl {
 public:
  explicit ViewCellsBlock(const Config& c)
      : vc_(c.pc, c.behaviour), initial_{double(c.pc.dim_xy / 2), double(c.pc.dim_xy / 2), double(c.pc.dim_th / 2)} {}
  void process(BlockContext& ctx) override {
    const ViewMatchMsg* m = read_one<ViewMatchMsg>(ctx, "match");
    if (!m) throw std::logic_error("FB2: no view match");
    const CentreMsg* cm = read_one<CentreMsg>(ctx, "centre");  // empty on frame 0 (delay edge)
    const PoseCellCentre c = cm ? PoseCellCentre{cm->x, cm->y, cm->th} : initial_;
    ViewCells::Result r = vc_.on_view_template(m->vt, m->rel_rad, c);
    InjectMsg o;
    o.vt = r.vt;
    o.prev_vt = r.prev_vt;
    o.vt_count = std::uint32_t(vc_.size());
    o.inject = r.injection.inject;
    o.x = r.injection.x;
    o.y = r.injection.y;
    o.th = r.injection.th;
    o.energy = r.injection.energy;
    o.vt_delta_pc_th = r.vt_delta_pc_th;
    write_one(ctx, "inject", o);
  }

 private:
  ViewCells vc_;
  PoseCellCentre initial_;
};

class PoseCellBlock final : public BlockImpl {
 public:
  explicit PoseCellBlock(const Config& c) : net_(c.pc, c.behaviour), dec_(c.pc, c.behaviour) {}
  void process(BlockContext& ctx) override {
    const InjectMsg* in = read_one<InjectMsg>(ctx, "inject");
    const OdomMsg* od = read_one<OdomMsg>(ctx, "odom");
    if (!in || !od) throw std::logic_error("FB3: missing input");
    // §1: the view template first, then the odometry step, then the action decision.
    Injection inj{in->inject != 0, in->x, in->y, in->th, in->energy};
    net_.inject(inj);
    vt_update_ = true;
    if (od->valid) {
      net_.step(od->v * od->dt, od->omega * od->dt, ctx.pool());
      odo_update_ = true;
    }
    ActionResult a;
    a.src = a.dst = dec_.current();
    if (vt_update_ && odo_update_) {
      a = dec_.decide(net_.centre(), in->vt, in->prev_vt, in->vt_count, in->vt_delta_pc_th);
      vt_update_ = odo_update_ = false;
    }
    const PoseCellCentre& c = net_.centre();
    write_one(ctx, "centre", CentreMsg{c.x, c.y, c.th});
    write_one(ctx, "action", ActionMsg{std::uint32_t(a.action), a.src, a.dst, a.vt, a.rel_rad});
  }

 private:
  PoseCellNetwork net_;
  ExperienceDecider dec_;
  bool vt_update_ = false, odo_update_ = false;
};

class MapUpdateBlock final : public BlockImpl {
 public:
  explicit MapUpdateBlock(const Config& c) : acc_(c.em, c.behaviour), goal_every_(c.em.goal_every_frames) {}
  void process(BlockContext& ctx) override {
    const OdomMsg* od = read_one<OdomMsg>(ctx, "odom");
    if (!od) throw std::logic_error("FB4: no odometry");
    // The previous frame's map (delay-1 edges; empty on frame 0).
    const MapStateMsg* st = read_one<MapStateMsg>(ctx, "state");
    MapView map;
    map.nodes = ctx.input_as<Experience>("map_nodes");
    map.links = ctx.input_as<Link>("map_links");
    if (st) {
      map.current = st->current;
      acc_.apply(AccumulatorReset{st->reset != 0, st->reset_phi, st->reset_time != 0});
    }
    if (od->valid) {
      acc_.integrate(od->v, od->omega, od->dt);
      // Goals: every K frames, one at an experience created earlier (half-way through the map).
      if (goal_every_ > 0 && ctx.frame() > 0 && ctx.frame() % goal_every_ == 0 && !map.nodes.empty()) {
        const Experience& g = map.nodes[map.nodes.size() / 2];
        planner_.add_goal(map, g.x, g.y);
      }
      if (planner_.pending() > 0) planner_.update(map, acc_.time());
    }
    const Accumulated& a = acc_.accumulated();
    write_one(ctx, "acc", AccumulatedMsg{a.dx, a.dy, a.phi, a.tau});
    write_one(ctx, "pose", PoseMsg{acc_.x(), acc_.y(), acc_.th(), acc_.time()});
    const NavigationState& n = planner_.state();
    write_one(ctx, "nav", NavMsg{n.goal, n.waypoint, n.subgoal_distance, n.subgoal_bearing, n.goals_set, n.reached, n.timed_out,
                                 n.unreachable});
  }

 private:
  OdometryAccumulator acc_;
  GoalPlanner planner_;
  int goal_every_;
};

class MapBlock final : public BlockImpl {
 public:
  explicit MapBlock(const Config& c) : map_(c.em, c.behaviour) {}
  void process(BlockContext& ctx) override {
    const ActionMsg* am = read_one<ActionMsg>(ctx, "action");
    const AccumulatedMsg* ac = read_one<AccumulatedMsg>(ctx, "acc");
    if (!am || !ac) throw std::logic_error("FB5: missing input");
    ActionResult a{Action(am->action), am->src, am->dst, am->vt, am->rel_rad};
    const std::uint64_t closures = map_.loop_closures();
    AccumulatorReset r = map_.process(a, Accumulated{ac->dx, ac->dy, ac->phi, ac->tau}, ctx.frame());
    MapStateMsg s;
    s.current = map_.current();
    s.experiences = std::uint32_t(map_.experiences().size());
    s.links = std::uint32_t(map_.links().size());
    s.action = am->action;
    s.src = am->src;
    s.dst = am->dst;
    s.reset = r.reset;
    s.reset_time = r.reset_time;
    s.reset_phi = r.phi;
    s.loop_closures = map_.loop_closures();
    s.closure = s.loop_closures != closures;
    if (!map_.experiences().empty()) {
      const Experience& e = map_.experiences()[s.current];
      s.x = e.x;
      s.y = e.y;
      s.th = e.th;
    }
    write_one(ctx, "state", s);
    ctx.write_output<Experience>("map_nodes", map_.experiences());
    ctx.write_output<Link>("map_links", map_.links());
  }

 private:
  ExperienceMap map_;
};

class SinkBlock final : public BlockImpl {
 public:
  explicit SinkBlock(std::shared_ptr<RunRecord> r) : rec_(std::move(r)) {}
  void process(BlockContext& ctx) override {
    const ViewMatchMsg* m = read_one<ViewMatchMsg>(ctx, "match");
    const MapStateMsg* s = read_one<MapStateMsg>(ctx, "state");
    const PoseMsg* p = read_one<PoseMsg>(ctx, "pose");
    const NavMsg* n = read_one<NavMsg>(ctx, "nav");
    const TruthMsg* t = read_one<TruthMsg>(ctx, "truth");
    if (!m || !s || !p || !n || !t) throw std::logic_error("Sink: missing input");
    FrameRecord f;
    f.frame = ctx.frame();
    f.time = t->time;
    f.templates = m->templates;
    f.experience = s->current;
    f.action = s->action;
    f.has_experience = s->experiences > 0;
    f.ex = s->x;
    f.ey = s->y;
    f.eth = s->th;
    f.odometry = *p;
    f.truth = *t;
    rec_->frames.push_back(f);
    if (s->closure) rec_->closures.emplace_back(ctx.frame(), s->dst);
    auto nodes = ctx.input_as<Experience>("map_nodes");
    auto links = ctx.input_as<Link>("map_links");
    rec_->nodes.assign(nodes.begin(), nodes.end());
    rec_->links.assign(links.begin(), links.end());
    rec_->last_state = *s;
    rec_->nav = *n;
    rec_->templates = m->templates;
  }

 private:
  std::shared_ptr<RunRecord> rec_;
};

// The opencl kind, for the blocks that have one in this build (opencl/opencl_blocks.hpp).
void with_opencl(BlockSpec& b) {
  if (has_opencl_block(b.id)) b.kinds.push_back("opencl");
}

}  // namespace

Graph build_graph(const Config& c, int width, int height) {
  Graph g;
  g.name = "ratslam";
  const std::uint64_t image_bytes = sizeof(ImageHeader) + std::uint64_t(width) * height;
  const std::uint64_t nodes_bytes = kNominalExperiences * sizeof(Experience);
  const std::uint64_t links_bytes = kNominalExperiences * sizeof(Link);
  const std::string ns = "adequa::ratslam::";
  BlockSpec src{.id = "Source", .group = "Input", .kinds = {"cpu"}, .io = true};
  src.outputs = {{"image", "ratslam.Image"}, {"truth", "ratslam.Truth"}};
  if (!c.use_visual_odometry) src.outputs["odom"] = "ratslam.Odom";
  g.add_block(src);
  if (c.use_visual_odometry) {
    BlockSpec vo{.id = "VO", .group = "Visual odometry", .kinds = {"cpu"}};
    vo.inputs = {{"image", "ratslam.Image"}};
    vo.outputs = {{"odom", "ratslam.Odom"}};
    vo.functions = {ns + "VisualOdometry::process", ns + "VisualOdometry::column_profile", ns + "VisualOdometry::best_shift"};
    g.add_block(vo);
  }
  BlockSpec fb1{.id = "FB1", .group = "Local view", .kinds = {"cpu", "cpu_pool"}};
  with_opencl(fb1);
  fb1.inputs = {{"image", "ratslam.Image"}};
  fb1.outputs = {{"match", "ratslam.ViewMatch"}};
  fb1.functions = {ns + "LocalView::preprocess", ns + "LocalView::patch_normalise", ns + "LocalView::compare",
                   ns + "LocalView::search", ns + "sad", ns + "LocalView::process"};
  fb1.splittable = true;  // templates are independent
  g.add_block(fb1);
  BlockSpec fb2{.id = "FB2", .group = "Pose cells", .kinds = {"cpu"}};
  with_opencl(fb2);
  fb2.inputs = {{"match", "ratslam.ViewMatch"}, {"centre", "ratslam.Centre"}};
  fb2.outputs = {{"inject", "ratslam.Inject"}};
  fb2.functions = {ns + "ViewCells::on_view_template", ns + "ViewCells::energy"};
  g.add_block(fb2);
  BlockSpec fb3{.id = "FB3", .group = "Pose cells", .kinds = {"cpu", "cpu_pool"}};
  with_opencl(fb3);
  fb3.inputs = {{"inject", "ratslam.Inject"}, {"odom", "ratslam.Odom"}};
  fb3.outputs = {{"centre", "ratslam.Centre"}, {"action", "ratslam.Action"}};
  fb3.functions = {ns + "PoseCellNetwork::inject", ns + "PoseCellNetwork::attractor", ns + "PoseCellNetwork::conv_xy",
                   ns + "PoseCellNetwork::translate", ns + "PoseCellNetwork::translate_layer", ns + "PoseCellNetwork::rotate",
                   ns + "PoseCellNetwork::find_centre", ns + "ExperienceDecider::decide"};
  g.add_block(fb3);
  BlockSpec fb4{.id = "FB4", .group = "Experience map", .kinds = {"cpu"}};
  fb4.inputs = {{"odom", "ratslam.Odom"}, {"state", "ratslam.MapState"}, {"map_nodes", "ratslam.Experiences"},
                {"map_links", "ratslam.Links"}};
  fb4.outputs = {{"acc", "ratslam.Accumulated"}, {"pose", "ratslam.Pose"}, {"nav", "ratslam.Nav"}};
  fb4.functions = {ns + "OdometryAccumulator::integrate", ns + "GoalPlanner::update", ns + "GoalPlanner::shortest_paths",
                   ns + "GoalPlanner::add_goal"};
  with_opencl(fb4);
  g.add_block(fb4);
  BlockSpec fb5{.id = "FB5", .group = "Experience map", .kinds = {"cpu"}};
  with_opencl(fb5);
  // Flagged: FB5's opencl relaxation is the parallel Jacobi variant, not the cpu's Gauss–Seidel
  // sweep; it gives the same map structure and poses within a tolerance, not the same bits.
  if (fb5.has_kind("opencl")) fb5.params["opencl_relaxation"] = "jacobi";
  fb5.inputs = {{"action", "ratslam.Action"}, {"acc", "ratslam.Accumulated"}};
  fb5.outputs = {{"state", "ratslam.MapState"}, {"map_nodes", "ratslam.Experiences"}, {"map_links", "ratslam.Links"}};
  fb5.functions = {ns + "ExperienceMap::process", ns + "ExperienceMap::apply", ns + "ExperienceMap::relax"};
  g.add_block(fb5);
  BlockSpec sink{.id = "Sink", .group = "Output", .kinds = {"cpu"}, .io = true};
  sink.inputs = {{"match", "ratslam.ViewMatch"}, {"state", "ratslam.MapState"}, {"map_nodes", "ratslam.Experiences"},
                 {"map_links", "ratslam.Links"}, {"pose", "ratslam.Pose"}, {"nav", "ratslam.Nav"}, {"truth", "ratslam.Truth"}};
  g.add_block(sink);

  const std::string odom_from = c.use_visual_odometry ? "VO" : "Source";
  if (c.use_visual_odometry) g.connect("Source", "image", "VO", "image", image_bytes);
  g.connect("Source", "image", "FB1", "image", image_bytes);
  g.connect("FB1", "match", "FB2", "match", sizeof(ViewMatchMsg));
  g.connect("FB3", "centre", "FB2", "centre", sizeof(CentreMsg), 1);
  g.connect("FB2", "inject", "FB3", "inject", sizeof(InjectMsg));
  g.connect(odom_from, "odom", "FB3", "odom", sizeof(OdomMsg));
  g.connect(odom_from, "odom", "FB4", "odom", sizeof(OdomMsg));
  g.connect("FB5", "state", "FB4", "state", sizeof(MapStateMsg), 1);
  g.connect("FB5", "map_nodes", "FB4", "map_nodes", nodes_bytes, 1);
  g.connect("FB5", "map_links", "FB4", "map_links", links_bytes, 1);
  g.connect("FB3", "action", "FB5", "action", sizeof(ActionMsg));
  g.connect("FB4", "acc", "FB5", "acc", sizeof(AccumulatedMsg));
  g.connect("FB1", "match", "Sink", "match", sizeof(ViewMatchMsg));
  g.connect("FB5", "state", "Sink", "state", sizeof(MapStateMsg));
  g.connect("FB5", "map_nodes", "Sink", "map_nodes", nodes_bytes);
  g.connect("FB5", "map_links", "Sink", "map_links", links_bytes);
  g.connect("FB4", "pose", "Sink", "pose", sizeof(PoseMsg));
  g.connect("FB4", "nav", "Sink", "nav", sizeof(NavMsg));
  g.connect("Source", "truth", "Sink", "truth", sizeof(TruthMsg));
  g.validate("ratslam graph");
  return g;
}

std::unique_ptr<BlockImpl> make_ratslam_block(const std::string& id, const std::string& kind, const Config& c,
                                              std::shared_ptr<const Dataset> dataset, std::shared_ptr<RunRecord> record) {
  const bool parallel_ok = id == "FB1" || id == "FB3";
  if (kind != "cpu" && !(kind == "cpu_pool" && parallel_ok))
    throw InputError("mapping: " + id, "unit kind \"" + kind + "\"", parallel_ok ? "cpu or cpu_pool" : "cpu");
  if (id == "Source") return std::make_unique<SourceBlock>(std::move(dataset), c);
  if (id == "VO") return std::make_unique<VisualOdometryBlock>(c);
  if (id == "FB1") return std::make_unique<LocalViewBlock>(c);
  if (id == "FB2") return std::make_unique<ViewCellsBlock>(c);
  if (id == "FB3") return std::make_unique<PoseCellBlock>(c);
  if (id == "FB4") return std::make_unique<MapUpdateBlock>(c);
  if (id == "FB5") return std::make_unique<MapBlock>(c);
  if (id == "Sink") return std::make_unique<SinkBlock>(std::move(record));
  throw InputError("ratslam graph", "block \"" + id + "\"", "Source, VO, FB1 ... FB5 or Sink");
}

}  // namespace adequa::ratslam
