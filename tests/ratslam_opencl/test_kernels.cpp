// Each RatSLAM device engine against the scalar cpu code on the same inputs (ratslam.md §2–§4):
// the local view, the view-cell records and the pose-cell network give the cpu's bits; the
// parallel relaxation matches its own scalar reference and stays close to Gauss–Seidel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/messages.hpp"
#include "algorithms/ratslam/pose_cells.hpp"
#include "common.hpp"
#ifdef ADEQUA_HAVE_OPENCL
#include "algorithms/ratslam/opencl/device_blocks.hpp"
#endif

using namespace adequa;
using namespace adequa::ratslam;
using namespace adequa::ratslam::testing;

#ifdef ADEQUA_HAVE_OPENCL
using namespace adequa::ratslam::opencl;

namespace {

struct DeviceFixture : OpenClUnitFixture {};

std::vector<std::byte> image_message(const cv::Mat& grey, std::int64_t frame) {
  std::vector<std::byte> m(sizeof(ImageHeader) + std::size_t(grey.cols) * grey.rows);
  ImageHeader h{grey.cols, grey.rows, frame, 0.1 * double(frame)};
  std::memcpy(m.data(), &h, sizeof h);
  for (int y = 0; y < grey.rows; ++y) std::memcpy(m.data() + sizeof h + std::size_t(y) * grey.cols, grey.ptr(y), std::size_t(grey.cols));
  return m;
}

// Runs the cpu LocalView and the device engine side by side over the dataset's frames.
void compare_local_view(OpenClUnit& u, const Config& c, int frames, int* learnt_out, int* matched_out) {
  auto ds = small_panoramic_dataset();
  LocalView cpu(c.lv, c.behaviour);
  LocalViewDevice dev(u, c.lv, c.behaviour);
  DeviceArray image, match;
  match.reserve(u, sizeof(ViewMatchMsg));
  std::vector<float> view(std::size_t(c.lv.template_x) * c.lv.template_y);
  int learnt = 0, matched = 0;
  for (int f = 0; f < frames; ++f) {
    cv::Mat grey = ds->frame(std::size_t(f)).left;
    const double mean = cpu.preprocess(grey.data, grey.cols, grey.rows, grey.step[0], view.data());
    const ViewResult r = cpu.process(view.data(), mean, nullptr);
    auto msg = image_message(grey, f);
    image.reserve(u, msg.size());
    write_bytes(u, image.mem(), 0, msg.size(), msg.data());
    // Before process (which may append the view), the device's view and mean of this frame.
    dev.enqueue_preprocess(image.mem());
    ASSERT_EQ(dev.read_view(), view) << "frame " << f;
    ASSERT_EQ(dev.read_mean(), mean) << "frame " << f;
    const ViewMatchMsg m = dev.process(image.mem(), match.mem());
    ASSERT_EQ(m.vt, r.vt) << "frame " << f;
    ASSERT_EQ(m.learnt != 0, r.learnt) << "frame " << f;
    ASSERT_EQ(m.templates, cpu.store().size()) << "frame " << f;
    ASSERT_EQ(m.rel_rad, r.rel_rad) << "frame " << f;
    ASSERT_EQ(m.error, std::isfinite(r.error) ? r.error : -1) << "frame " << f;
    (r.learnt ? learnt : matched)++;
  }
  EXPECT_EQ(dev.read_store(), cpu.store().pixels);
  u.finish_and_collect_ns();
  *learnt_out = learnt;
  *matched_out = matched;
}

}  // namespace

TEST_F(DeviceFixture, LocalViewPanoramicIsBitIdentical) {
  int learnt = 0, matched = 0;
  compare_local_view(*u, small_config(), 160, &learnt, &matched);
  // Both branches of the decision were exercised: templates learnt and revisits matched.
  EXPECT_GT(learnt, 10);
  EXPECT_GT(matched, 10);
}

TEST_F(DeviceFixture, LocalViewNonPanoramicGlobalNormalisationIsBitIdentical) {
  // St Lucia's matching (shifted central window, step 1) and global normalisation, with a crop.
  Config c = small_config({{"vt_panoramic", false}, {"vt_shift_match", 5}, {"vt_step_match", 1}, {"vt_patch_normalise", 0},
                           {"vt_normalisation", 0.4}, {"vt_match_threshold", 0.085}, {"image_crop_y_min", 4},
                           {"image_crop_y_max", 44}, {"image_crop_x_min", 10}, {"image_crop_x_max", 230}});
  int learnt = 0, matched = 0;
  compare_local_view(*u, c, 120, &learnt, &matched);
  EXPECT_GT(learnt, 3);
  EXPECT_GT(matched, 3);
}

TEST_F(DeviceFixture, LocalViewCompatFlatPatchesAreBitIdentical) {
  // --compat openratslam: flat patches become 1.0 (§8.14); a dataset with a flat sky exercises it.
  Config c = load_config("new_college", "openratslam", json{{"exp_loops", 20}});
  int learnt = 0, matched = 0;
  compare_local_view(*u, c, 60, &learnt, &matched);
  EXPECT_GT(learnt, 0);
}

TEST_F(DeviceFixture, ViewCellsAreBitIdentical) {
  for (const char* compat : {"", "openratslam"}) {
    SCOPED_TRACE(compat);
    Config c = load_config("new_college", compat, json::object());
    ViewCells cpu(c.pc, c.behaviour);
    ViewCellsDevice dev(*u, c.pc, c.behaviour);
    DeviceArray match, centre, inject;
    match.reserve(*u, sizeof(ViewMatchMsg));
    centre.reserve(*u, sizeof(CentreMsg));
    inject.reserve(*u, sizeof(InjectMsg));
    std::mt19937 rng(5);
    std::uint32_t templates = 0;
    int injections = 0;
    for (int f = 0; f < 200; ++f) {
      // New templates at first, then mostly revisits of old ones, repeated for a few frames.
      ViewMatchMsg m;
      if (templates < 25 || rng() % 5 == 0) m.vt = templates++;
      else m.vt = (f % 7 < 4 && f > 0) ? std::uint32_t(rng() % templates) : std::uint32_t((f / 3) % templates);
      m.rel_rad = (double(rng() % 1000) / 1000.0 - 0.5) * 6.0;
      const PoseCellCentre pc{double(rng() % 3000) / 100.0, double(rng() % 3000) / 100.0, double(rng() % 3600) / 100.0};
      CentreMsg cm{pc.x, pc.y, pc.th};
      const bool first = f == 0;
      write_bytes(*u, match.mem(), 0, sizeof m, &m);
      write_bytes(*u, centre.mem(), 0, sizeof cm, &cm);
      const PoseCellCentre initial{double(c.pc.dim_xy / 2), double(c.pc.dim_xy / 2), double(c.pc.dim_th / 2)};
      const ViewCells::Result r = cpu.on_view_template(m.vt, m.rel_rad, first ? initial : pc);
      dev.process(match.mem(), first ? nullptr : centre.mem(), inject.mem());
      InjectMsg o;
      read_bytes(*u, inject.mem(), 0, sizeof o, &o);
      ASSERT_EQ(o.vt, r.vt) << f;
      ASSERT_EQ(o.prev_vt, r.prev_vt) << f;
      ASSERT_EQ(o.vt_count, cpu.size()) << f;
      ASSERT_EQ(o.inject != 0, r.injection.inject) << f;
      ASSERT_EQ(o.x, r.injection.x) << f;
      ASSERT_EQ(o.y, r.injection.y) << f;
      ASSERT_EQ(o.th, r.injection.th) << f;
      ASSERT_EQ(o.energy, r.injection.energy) << f;
      ASSERT_EQ(o.vt_delta_pc_th, r.vt_delta_pc_th) << f;
      injections += o.inject;
    }
    auto decay = dev.read_decay();
    ASSERT_EQ(decay.size(), cpu.size());
    for (std::size_t v = 0; v < decay.size(); ++v) ASSERT_EQ(decay[v], cpu.decay(v)) << v;
    EXPECT_GT(injections, 10);
    u->finish_and_collect_ns();
  }
}

namespace {
void compare_pose_cells(OpenClUnit& u, const Config& c, const std::vector<std::pair<double, double>>& motion, int* frames_differing) {
  PoseCellNetwork cpu(c.pc, c.behaviour);
  PoseCellsDevice dev(u, c.pc, c.behaviour);
  DeviceArray inject;
  inject.reserve(u, sizeof(InjectMsg));
  std::mt19937 rng(11);
  int differing = 0;
  for (std::size_t f = 0; f < motion.size(); ++f) {
    Injection in;
    if (f % 4 == 1) {
      in.inject = true;
      in.x = int(rng() % std::uint32_t(c.pc.dim_xy));
      in.y = int(rng() % std::uint32_t(c.pc.dim_xy));
      in.th = int(rng() % std::uint32_t(c.pc.dim_th));
      in.energy = 0.05 + 0.001 * double(rng() % 100);
    }
    InjectMsg m;
    m.inject = in.inject;
    m.x = in.x;
    m.y = in.y;
    m.th = in.th;
    m.energy = in.energy;
    write_bytes(u, inject.mem(), 0, sizeof m, &m);
    cpu.inject(in);
    dev.enqueue_inject(inject.mem());
    cpu.step(motion[f].first, motion[f].second, nullptr);
    const PoseCellCentre& dc = dev.step(motion[f].first, motion[f].second);
    const std::vector<float> a = dev.read_activity();
    ASSERT_EQ(a.size(), cpu.activity().size());
    double sum = 0, worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      sum += a[i];
      worst = std::max(worst, double(std::fabs(a[i] - cpu.activity()[i])));
    }
    // Bit-identical in practice; the tree-summed normalising total may (about once in 10^7
    // frames) round 1/total to the neighbouring float, a relative change of 6e-8.
    if (worst != 0) ++differing;
    ASSERT_LE(worst, 1e-7) << "frame " << f;
    ASSERT_NEAR(sum, 1.0, 1e-3) << "frame " << f;
    ASSERT_NEAR(dc.x, cpu.centre().x, 1e-9) << "frame " << f;
    ASSERT_NEAR(dc.y, cpu.centre().y, 1e-9) << "frame " << f;
    ASSERT_NEAR(dc.th, cpu.centre().th, 1e-9) << "frame " << f;
  }
  u.finish_and_collect_ns();
  *frames_differing = differing;
}
}  // namespace

TEST_F(DeviceFixture, PoseCellsMatchTheScalarNetwork) {
  // Forwards, backwards, turning both ways, standing, and a step of more than one cell.
  std::vector<std::pair<double, double>> motion;
  for (int f = 0; f < 40; ++f) {
    const double v = f < 12 ? 0.4 : f < 20 ? -0.3 : f < 24 ? 0.0 : f < 28 ? 1.7 : 0.2;
    const double w = f < 6 ? 0.0 : f < 16 ? 0.12 : f < 32 ? -0.31 : 0.05;
    motion.emplace_back(v, w);
  }
  for (const char* compat : {"", "openratslam"}) {
    SCOPED_TRACE(compat);
    int differing = 0;
    compare_pose_cells(*u, load_config("new_college", compat, json::object()), motion, &differing);
    EXPECT_EQ(differing, 0) << "frames whose activity was not bit-identical";
  }
  // A non-square use of the defines: iRat's 11×11×36 grid.
  int differing = 0;
  compare_pose_cells(*u, load_config("irat", "", json::object()), std::vector<std::pair<double, double>>(12, {0.01, 0.2}), &differing);
  EXPECT_EQ(differing, 0);
}

namespace {
// A loop map: a drifting chain of n nodes and a closing link with the true geometry.
void loop_map(int n, std::vector<Experience>& nodes, std::vector<Link>& links) {
  const double pi = std::acos(-1.0);
  nodes.clear();
  links.clear();
  for (int i = 0; i < n; ++i) {
    const double a = 2 * pi * i / n;
    nodes.push_back({10 * std::cos(a) * (1 + 0.004 * i), 10 * std::sin(a) * (1 + 0.004 * i), a + pi / 2 + 0.002 * i, std::uint32_t(i), i});
  }
  auto link = [&](int a, int b) {
    const double pi2 = std::acos(-1.0);
    const double ta = 2 * pi2 * a / n, tb = 2 * pi2 * b / n;
    const double dx = 10 * (std::cos(tb) - std::cos(ta)), dy = 10 * (std::sin(tb) - std::sin(ta));
    const double tha = ta + pi2 / 2, thb = tb + pi2 / 2;
    Link l;
    l.from = std::uint32_t(a);
    l.to = std::uint32_t(b);
    l.d = std::hypot(dx, dy);
    l.h = std::remainder(std::atan2(dy, dx) - tha, 2 * pi2);
    l.f = std::remainder(thb - tha, 2 * pi2);
    l.t = 1;
    links.push_back(l);
  };
  for (int i = 0; i + 1 < n; ++i) link(i, i + 1);
  link(n - 1, 0);
  link(n / 2, 3);
}
double residual(const std::vector<Experience>& nodes, const std::vector<Link>& links) {
  double s = 0;
  for (const Link& l : links) {
    const Experience& a = nodes[l.from];
    const Experience& b = nodes[l.to];
    s += std::hypot(b.x - (a.x + l.d * std::cos(a.th + l.h)), b.y - (a.y + l.d * std::sin(a.th + l.h)));
  }
  return s / double(links.size());
}
}  // namespace

TEST_F(DeviceFixture, JacobiRelaxationMatchesItsScalarReference) {
  std::vector<Experience> nodes;
  std::vector<Link> links;
  loop_map(150, nodes, links);
  ExperienceMapParams p;
  p.correction = 0.5;
  p.loops = 100;
  std::vector<Experience> ref = nodes;
  relax_jacobi(ref, links, p.correction, p.loops);
  // Both launch shapes: one work group for all iterations, and two launches per iteration.
  for (std::size_t limit : {std::size_t(1) << 30, std::size_t(0)}) {
  SCOPED_TRACE(limit ? "one work group" : "two launches per iteration");
  MapDevice dev(*u, p, Behaviour{});
  dev.set_single_group_limit(limit);
  dev.load(nodes, links);
  dev.enqueue_relax();
  const std::vector<Experience> got = dev.read_nodes();
  ASSERT_EQ(got.size(), ref.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    // Device cos/sin may differ from the host's by a few ulp: 1e-9 m after 100 iterations.
    ASSERT_NEAR(got[i].x, ref[i].x, 1e-9) << i;
    ASSERT_NEAR(got[i].y, ref[i].y, 1e-9) << i;
    ASSERT_NEAR(got[i].th, ref[i].th, 1e-9) << i;
    EXPECT_EQ(got[i].vt, nodes[i].vt);
    EXPECT_EQ(got[i].frame, nodes[i].frame);
  }
  }
  u->finish_and_collect_ns();
}

TEST(RatslamJacobi, ConvergesWhereGaussSeidelDoes) {
  // The flagged variant is a different iteration towards the same answer. One link: both satisfy
  // it in one pass with c = 0.5 (ratslam.md §9's oracle). A loop whose links are consistent (built
  // from true poses) with node positions pushed off: both bring the residual to ~0.
  for (int jacobi = 0; jacobi < 2; ++jacobi) {
    std::vector<Experience> nodes = {{0, 0, 0.3, 0, 0}, {2.5, 0.4, 0.3, 1, 1}};
    std::vector<Link> links = {{0, 1, 2.0, 0.1, 0.0, 1.0}};
    ExperienceMapParams p;
    p.correction = 0.5;
    p.loops = 1;
    if (jacobi) {
      relax_jacobi(nodes, links, 0.5, 1);
    } else {
      ExperienceMap gs(p, Behaviour{});
      for (const Experience& e : nodes) gs.add_experience(e);
      gs.add_link(links[0]);
      gs.relax();
      nodes = gs.experiences();
    }
    EXPECT_LT(residual(nodes, links), 1e-12) << (jacobi ? "jacobi" : "gauss-seidel");
  }
  std::vector<Experience> truth, start;
  std::vector<Link> links;
  loop_map(40, truth, links);
  const double pi = std::acos(-1.0);
  for (int i = 0; i < 40; ++i) {  // the true poses, positions pushed off by up to 0.5 m
    const double a = 2 * pi * i / 40;
    start.push_back({10 * std::cos(a) + 0.5 * std::sin(3.0 * i), 10 * std::sin(a) + 0.5 * std::cos(5.0 * i), a + pi / 2, std::uint32_t(i), i});
  }
  const double before = residual(start, links);
  std::vector<Experience> jac = start;
  relax_jacobi(jac, links, 0.5, 2000);
  ExperienceMapParams p;
  p.correction = 0.5;
  p.loops = 2000;
  ExperienceMap gs(p, Behaviour{});
  for (const Experience& e : start) gs.add_experience(e);
  for (const Link& l : links) gs.add_link(l);
  gs.relax();
  EXPECT_GT(before, 0.1);
  EXPECT_LT(residual(jac, links), 1e-3 * before);
  EXPECT_LT(residual(gs.experiences(), links), 1e-3 * before);
}

#else
TEST(RatslamOpenCl, NotBuilt) { GTEST_SKIP() << "built without OpenCL (ADEQUA_OPENCL=OFF)"; }
#endif
