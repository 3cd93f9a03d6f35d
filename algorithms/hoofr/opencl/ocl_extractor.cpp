// The HOOFR extractor on an OpenCL device (ocl_hoofr.hpp says what runs where).
#ifdef ADEQUA_HAVE_OPENCL
#include <algorithm>
#include <cmath>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#include "harness/util/error.hpp"

namespace adequa::hoofr::ocl {

using adequa::ocl::set_args;

namespace {
// The total order of hoofr.md §2.9 used by HoofrExtractor::detect_level: score descending, then
// y, then x.
struct ByScore {
  bool operator()(const Corner& a, const Corner& b) const {
    if (a.score != b.score) return a.score > b.score;
    if (a.y != b.y) return a.y < b.y;
    return a.x < b.x;
  }
};

// cv::resize's INTER_LINEAR coefficient tables for 8-bit images (what OpenCV 4.6 computes for a
// target size: scale = 1 / (dst/src) in double, the source coordinate (d + 0.5) scale - 0.5
// rounded to float, 11-bit fixed-point weights; columns clamp to the border with weight 0, rows
// only clamp their indices). Checked against cv::resize pixel for pixel in tests/hoofr_opencl.
void linear_table(int src, int dst, bool clamp_weight, std::vector<int>& ofs, std::vector<int>& alpha) {
  const double scale = 1.0 / (double(dst) / double(src));
  ofs.resize(std::size_t(dst));
  alpha.resize(2 * std::size_t(dst));
  for (int d = 0; d < dst; ++d) {
    float f = float((d + 0.5) * scale - 0.5);
    int s = int(std::floor(f));
    f -= float(s);
    if (clamp_weight) {
      if (s < 0) f = 0, s = 0;
      if (s >= src - 1) f = 0, s = src - 1;
    }
    ofs[std::size_t(d)] = s;
    alpha[2 * std::size_t(d)] = cv::saturate_cast<short>((1.f - f) * 2048);
    alpha[2 * std::size_t(d) + 1] = cv::saturate_cast<short>(f * 2048);
  }
}
}  // namespace

OclExtractor::OclExtractor(Kernels& k, ExtractorOptions opts, std::vector<int> pairs) : k_(k), opts_(opts), ref_(opts, pairs) {
  // Resident tables: the pattern (8 scales x 256 orientations x 49 points x (dx, dy, sigma)),
  // orientation weights and pairs, descriptor pairs, Hessian taps.
  const RetinaPattern& pat = ref_.pattern();
  std::vector<float> pt(std::size_t(kScales) * kOrientations * kPoints * 3);
  for (int s = 0; s < kScales; ++s)
    for (int o = 0; o < kOrientations; ++o)
      for (int p = 0; p < kPoints; ++p) {
        const PatternPoint& q = pat.at(s, o, p);
        float* d = &pt[((std::size_t(s) * kOrientations + std::size_t(o)) * kPoints + std::size_t(p)) * 3];
        d[0] = q.dx;
        d[1] = q.dy;
        d[2] = q.sigma;
      }
  // The weights of HoofrExtractor's constructor: round(4096 d / |d|^2) from the scale-0 pattern.
  std::vector<std::int64_t> ow;
  std::vector<std::uint8_t> oab;
  for (const auto& [a, b] : orientation_pairs()) {
    const PatternPoint& pa = pat.at(0, 0, a);
    const PatternPoint& pb = pat.at(0, 0, b);
    const double dx = double(pa.dx) - pb.dx, dy = double(pa.dy) - pb.dy, n2 = dx * dx + dy * dy;
    ow.push_back(std::llround(4096.0 * dx / n2));
    ow.push_back(std::llround(4096.0 * dy / n2));
    oab.push_back(std::uint8_t(a));
    oab.push_back(std::uint8_t(b));
  }
  std::vector<std::uint8_t> pab;
  for (int idx : pairs) {
    auto [a, b] = pair_points(idx);
    pab.push_back(std::uint8_t(a));
    pab.push_back(std::uint8_t(b));
  }
  const HessianKernels& hk = hessian_kernels();
  std::vector<float> taps(hk.gxx.begin(), hk.gxx.end());
  taps.insert(taps.end(), hk.gyy.begin(), hk.gyy.end());
  taps.insert(taps.end(), hk.gxy.begin(), hk.gxy.end());
  cl_context ctx = k_.context();
  pattern_.ensure(ctx, pt.size() * 4);
  k_.write(pattern_.get(), 0, pt.size() * 4, pt.data());
  orient_w_.ensure(ctx, ow.size() * 8);
  k_.write(orient_w_.get(), 0, ow.size() * 8, ow.data());
  orient_ab_.ensure(ctx, oab.size());
  k_.write(orient_ab_.get(), 0, oab.size(), oab.data());
  pair_ab_.ensure(ctx, pab.size());
  k_.write(pair_ab_.get(), 0, pab.size(), pab.data());
  taps_.ensure(ctx, taps.size() * 4);
  k_.write(taps_.get(), 0, taps.size() * 4, taps.data());
}

void OclExtractor::build_tables(int w, int h) {
  if (w == tw_ && h == th_) return;
  tw_ = w;
  th_ = h;
  const int L = opts_.nlevels;
  sizes_.assign(std::size_t(L), cv::Size(w, h));
  for (int l = 1; l < L; ++l) {
    // HoofrExtractor::build_pyramid: (round(W / s^l), round(H / s^l)).
    const double sc = std::pow(opts_.scale_factor, l);
    sizes_[std::size_t(l)] = cv::Size(int(std::lround(w / sc)), int(std::lround(h / sc)));
  }
  level_off_.assign(std::size_t(L), 0);
  score_off_.assign(std::size_t(L), 0);
  tab_off_.assign(std::size_t(L), 0);
  cand_off_.assign(std::size_t(L), 0);
  cand_cap_.assign(std::size_t(L), 0);
  std::size_t pyr = 0, score = 0, cand = 0;
  std::vector<int> tab;
  for (int l = 0; l < L; ++l) {
    const cv::Size s = sizes_[std::size_t(l)];
    score_off_[std::size_t(l)] = score;
    score += std::size_t(s.area());
    // Strict 3x3 maxima cannot touch, so at most ceil(w/2) ceil(h/2) survive a level.
    cand_off_[std::size_t(l)] = cand;
    cand_cap_[std::size_t(l)] = std::size_t((s.width + 1) / 2) * std::size_t((s.height + 1) / 2);
    cand += 3 * cand_cap_[std::size_t(l)];
    if (l == 0) continue;
    level_off_[std::size_t(l)] = pyr;
    pyr += std::size_t(s.area());
    tab_off_[std::size_t(l)] = tab.size();
    const cv::Size p = sizes_[std::size_t(l - 1)];
    std::vector<int> xo, xa, yo, ya;
    linear_table(p.width, s.width, true, xo, xa);
    linear_table(p.height, s.height, false, yo, ya);
    tab.insert(tab.end(), xo.begin(), xo.end());
    tab.insert(tab.end(), xa.begin(), xa.end());
    tab.insert(tab.end(), yo.begin(), yo.end());
    tab.insert(tab.end(), ya.begin(), ya.end());
  }
  cl_context ctx = k_.context();
  pyr_.ensure(ctx, pyr);
  score_.ensure(ctx, score * 4);
  cand_.ensure(ctx, cand * 4);
  count_.ensure(ctx, std::size_t(L) * 4);
  tab_.ensure(ctx, tab.size() * 4);
  k_.write(tab_.get(), 0, tab.size() * 4, tab.data());
  integral_.ensure(ctx, std::size_t(w + 1) * std::size_t(h + 1) * 4);
}

void OclExtractor::run_pyramid(cl_mem image, std::size_t offset) {
  cl_kernel rk = k_.get("hoofr_resize");
  cl_mem tab = tab_.get(), pyr = pyr_.get();
  for (int l = 1; l < opts_.nlevels; ++l) {
    const cv::Size p = sizes_[std::size_t(l - 1)], s = sizes_[std::size_t(l)];
    cl_mem src = l == 1 ? image : pyr;
    const cl_int so = cl_int(l == 1 ? offset : level_off_[std::size_t(l - 1)]);
    set_args(rk, src, so, cl_int(p.width), cl_int(p.height), pyr, cl_int(level_off_[std::size_t(l)]), cl_int(s.width),
             cl_int(s.height), tab, cl_int(tab_off_[std::size_t(l)]));
    k_.launch("pyramid", rk, std::size_t(s.width), std::size_t(s.height));
  }
}

std::size_t OclExtractor::extract(cl_mem image, std::size_t offset, int w, int h, const std::function<cl_mem(std::size_t)>& alloc) {
  if (w <= 0 || h <= 0) throw InputError("HOOFR extractor input", "an empty image", "an 8-bit grey image");
  build_tables(w, h);
  run_pyramid(image, offset);
  const int L = opts_.nlevels;
  cl_mem pyr = pyr_.get(), score = score_.get(), cand = cand_.get(), count = count_.get();
  auto level_mem = [&](int l) { return l == 0 ? image : pyr; };
  auto level_off = [&](int l) { return cl_int(l == 0 ? offset : level_off_[std::size_t(l)]); };
  k_.fill_zero(count, 0, std::size_t(L) * 4);
  cl_kernel fk = k_.get("hoofr_fast"), nk = k_.get("hoofr_nms");
  for (int l = 0; l < L; ++l) {
    const cv::Size s = sizes_[std::size_t(l)];
    cl_mem src = level_mem(l);
    set_args(fk, src, level_off(l), cl_int(s.width), cl_int(s.height), cl_int(opts_.fast_threshold), score, cl_int(score_off_[std::size_t(l)]));
    k_.launch("fast", fk, std::size_t(s.width), std::size_t(s.height));
    set_args(nk, score, cl_int(score_off_[std::size_t(l)]), cl_int(s.width), cl_int(s.height), cl_int(opts_.edge_threshold), cand,
             cl_int(cand_off_[std::size_t(l)]), cl_int(cand_cap_[std::size_t(l)]), count, cl_int(l));
    k_.launch("fast_nms", nk, std::size_t(s.width), std::size_t(s.height));
  }
  std::vector<cl_uint> counts(static_cast<std::size_t>(L));
  k_.read(count, 0, counts.size() * 4, counts.data());
  // Host: the first cut (best 2n by FAST score), as detect_level does, per level.
  const std::vector<int> budget = level_budgets(opts_.nfeatures, opts_.scale_factor, L);
  const bool hess = opts_.score == ScoreType::hessian;
  std::vector<std::vector<Corner>> per(static_cast<std::size_t>(L));
  std::vector<int> raw;
  for (int l = 0; l < L; ++l) {
    const std::size_t n = std::min<std::size_t>(counts[std::size_t(l)], cand_cap_[std::size_t(l)]);
    raw.resize(3 * n);
    k_.read(cand, cand_off_[std::size_t(l)] * 4, raw.size() * 4, raw.data());
    std::vector<Corner>& c = per[std::size_t(l)];
    c.reserve(n);
    for (std::size_t i = 0; i < n; ++i) c.push_back({float(raw[3 * i]), float(raw[3 * i + 1]), float(raw[3 * i + 2]), l});
    if (!opts_.bucketing) {
      const std::size_t first = std::min(c.size(), std::size_t(2 * std::max(budget[std::size_t(l)], 0)));
      std::partial_sort(c.begin(), c.begin() + std::ptrdiff_t(first), c.end(), ByScore{});
      c.resize(first);
    }
  }
  // Device: the Hessian score of the kept corners, one launch per level.
  if (hess) {
    std::size_t total = 0;
    for (const auto& c : per) total += c.size();
    std::vector<int> xy;
    xy.reserve(2 * total);
    for (const auto& c : per)
      for (const Corner& k : c) {
        xy.push_back(int(k.x));
        xy.push_back(int(k.y));
      }
    cl_context ctx = k_.context();
    pts_.ensure(ctx, xy.size() * 4);
    resp_.ensure(ctx, total * 4);
    k_.write(pts_.get(), 0, xy.size() * 4, xy.data());
    cl_kernel hk = k_.get("hoofr_hessian");
    cl_mem taps = taps_.get();
    std::size_t at = 0;
    for (int l = 0; l < L; ++l) {
      const std::size_t n = per[std::size_t(l)].size();
      if (!n) continue;
      cl_mem src = level_mem(l), pts = pts_.get(), resp = resp_.get();
      set_args(hk, src, level_off(l), cl_int(sizes_[std::size_t(l)].width), pts, cl_int(at), cl_int(n), taps, resp);
      k_.launch("hessian", hk, n);
      at += n;
    }
    std::vector<float> r(total);
    k_.read(resp_.get(), 0, total * 4, r.data());
    at = 0;
    for (auto& c : per)
      for (Corner& k : c) k.score = r[at++];
  }
  // Host: the second cut (or bucketing), level-0 coordinates, the pattern border.
  std::vector<Corner> corners;
  for (int l = 0; l < L; ++l) {
    std::vector<Corner>& c = per[std::size_t(l)];
    const cv::Size s = sizes_[std::size_t(l)];
    if (!opts_.bucketing) {
      const std::size_t second = std::min(c.size(), std::size_t(std::max(budget[std::size_t(l)], 0)));
      std::partial_sort(c.begin(), c.begin() + std::ptrdiff_t(second), c.end(), ByScore{});
      c.resize(second);
    } else {
      keep_best_per_cell(c, s.width, s.height, opts_);
    }
    const float sc = float(std::pow(opts_.scale_factor, l));
    for (Corner& k : c) {
      k.x *= sc;
      k.y *= sc;
      if (ref_.inside_border(k.x, k.y, k.octave, w, h)) corners.push_back(k);
    }
  }
  // Device: integral image, orientation and descriptor, written straight into the record.
  const std::size_t n = corners.size();
  cl_mem out = alloc(feature_bytes(n));
  const FeatureHeader hdr{std::uint32_t(n), std::uint32_t(w), std::uint32_t(h), 0};
  k_.write(out, 0, sizeof hdr, &hdr);
  if (n) {
    std::vector<float> cf(4 * n);
    for (std::size_t i = 0; i < n; ++i) {
      cf[4 * i] = corners[i].x;
      cf[4 * i + 1] = corners[i].y;
      cf[4 * i + 2] = corners[i].score;
      cf[4 * i + 3] = float(corners[i].octave);
    }
    corners_.ensure(k_.context(), cf.size() * 4);
    k_.write(corners_.get(), 0, cf.size() * 4, cf.data());
    cl_mem I = integral_.get();
    cl_kernel ir = k_.get("hoofr_integral_rows"), ic = k_.get("hoofr_integral_cols");
    set_args(ir, image, cl_int(offset), cl_int(w), cl_int(h), I);
    k_.launch("integral", ir, std::size_t(h + 1));
    set_args(ic, I, cl_int(w), cl_int(h));
    k_.launch("integral", ic, std::size_t(w + 1));
    cl_kernel dk = k_.get("hoofr_describe");
    cl_mem cm = corners_.get(), pat = pattern_.get(), ow = orient_w_.get(), oab = orient_ab_.get(), pab = pair_ab_.get();
    set_args(dk, I, cl_int(w + 1), cm, cl_int(n), pat, ow, oab, pab, out);
    k_.launch("describe", dk, n);
  }
  return n;
}

FeatureSet OclExtractor::extract(const cv::Mat& image) {
  if (image.empty() || image.type() != CV_8UC1)
    throw InputError("HOOFR extractor input", image.empty() ? "an empty image" : "an image of type " + std::to_string(image.type()),
                     "an 8-bit grey image");
  const cv::Mat img = image.isContinuous() ? image : image.clone();
  upload_.ensure(k_.context(), img.total());
  k_.write(upload_.get(), 0, img.total(), img.data);
  DevBuf out;
  const std::size_t n = extract(upload_.get(), 0, img.cols, img.rows, [&](std::size_t bytes) {
    out.ensure(k_.context(), bytes);
    return out.get();
  });
  std::vector<std::byte> bytes(feature_bytes(n));
  k_.read(out.get(), 0, bytes.size(), bytes.data());
  return unpack_features(bytes, "device features");
}

std::vector<cv::Mat> OclExtractor::pyramid(const cv::Mat& image) {
  const cv::Mat img = image.isContinuous() ? image : image.clone();
  build_tables(img.cols, img.rows);
  upload_.ensure(k_.context(), img.total());
  k_.write(upload_.get(), 0, img.total(), img.data);
  run_pyramid(upload_.get(), 0);
  std::vector<cv::Mat> out{img.clone()};
  for (int l = 1; l < opts_.nlevels; ++l) {
    cv::Mat m(sizes_[std::size_t(l)], CV_8UC1);
    k_.read(pyr_.get(), level_off_[std::size_t(l)], m.total(), m.data);
    out.push_back(m);
  }
  k_.collect();
  return out;
}

}  // namespace adequa::hoofr::ocl
#endif
