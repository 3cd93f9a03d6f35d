// Stereo, brute-force and grid-restricted Hamming matching and vocabulary words on an OpenCL
// device; the host keeps only the filters that follow a search (thresholds, one query per train).
#ifdef ADEQUA_HAVE_OPENCL
#include <algorithm>
#include <cmath>
#include <cstring>

#include "algorithms/hoofr/opencl/ocl_hoofr.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::hoofr::ocl {

using adequa::ocl::set_args;

namespace {
// The largest float <= v and the smallest float >= v: a float compared with them decides as it
// would against the double v (the CPU compares float differences promoted to double).
float float_below(double v) {
  float f = float(v);
  if (double(f) > v) f = std::nextafter(f, -INFINITY);
  return f;
}
float float_above(double v) {
  float f = float(v);
  if (double(f) < v) f = std::nextafter(f, INFINITY);
  return f;
}
}  // namespace

std::vector<StereoMatch> OclMatcher::stereo(cl_mem left, int nl, cl_mem right, int nr, cl_mem limg, std::size_t loff, cl_mem rimg,
                                            std::size_t roff, int w, int h, double fx, const StereoOptions& o) {
  std::vector<StereoMatch> out;
  if (nl <= 0) return out;
  if (o.search > 30) throw InputError("stereo options", "search " + std::to_string(o.search), "at most 30 pixels (the cost array holds 64)");
  cl_context ctx = k_.context();
  std::vector<float> band(256);
  for (int oc = 0; oc < 256; ++oc) band[std::size_t(oc)] = float_below(o.row_band * std::pow(1.2, oc));
  band_.ensure(ctx, band.size() * 4);
  k_.write(band_.get(), 0, band.size() * 4, band.data());
  const double max_d = o.max_disparity > 0 ? o.max_disparity : fx;
  if (k_.fp64()) {
    const double rp[2] = {o.min_disparity, max_d};
    rp_.ensure(ctx, sizeof rp);
    k_.write(rp_.get(), 0, sizeof rp, rp);
  } else {
    const float rp[2] = {float(o.min_disparity), float(max_d)};
    rp_.ensure(ctx, sizeof rp);
    k_.write(rp_.get(), 0, sizeof rp, rp);
  }
  const bool sub = o.subpixel && limg && rimg;
  dummy_.ensure(ctx, 16);
  if (!sub) {
    limg = rimg = dummy_.get();
    loff = roff = 0;
  }
  out_.ensure(ctx, std::size_t(nl) * 8);
  disp_.ensure(ctx, std::size_t(nl) * 4);
  cl_kernel k = k_.get("hoofr_stereo");
  cl_mem b = band_.get(), rp = rp_.get(), om = out_.get(), dm = disp_.get();
  set_args(k, left, cl_int(nl), right, cl_int(std::max(nr, 0)), b, float_above(o.min_disparity), float_below(max_d), rp, limg, cl_int(loff), rimg,
           cl_int(roff), cl_int(w), cl_int(h), cl_int(sub ? 1 : 0), cl_int(o.patch), cl_int(o.search), cl_int(o.max_distance), om, dm);
  k_.launch("stereo_match", k, std::size_t(nl));
  std::vector<int> r(2 * std::size_t(nl));
  std::vector<float> d(static_cast<std::size_t>(nl));
  k_.read(om, 0, r.size() * 4, r.data());
  k_.read(dm, 0, d.size() * 4, d.data());
  for (int i = 0; i < nl; ++i) {
    const int j = r[2 * std::size_t(i)], dist = r[2 * std::size_t(i) + 1];
    if (j >= 0 && dist <= o.max_distance) out.push_back({i, j, d[std::size_t(i)], dist});
  }
  return out;
}

std::vector<int> OclMatcher::best2(const std::vector<Descriptor>& query, cl_mem train, std::size_t t_off, int nt) {
  cl_context ctx = k_.context();
  const std::size_t nq = query.size();
  q_.ensure(ctx, nq * 32);
  k_.write(q_.get(), 0, nq * 32, query.data());
  out_.ensure(ctx, nq * 12);
  cl_kernel k = k_.get("hoofr_match_bf");
  cl_mem qm = q_.get(), om = out_.get();
  set_args(k, qm, cl_int(0), cl_int(nq), train, cl_int(t_off), cl_int(nt), om);
  k_.launch("match_bruteforce", k, nq);
  std::vector<int> r(3 * nq);
  k_.read(om, 0, r.size() * 4, r.data());
  return r;
}

std::vector<Match> OclMatcher::bruteforce(const std::vector<Descriptor>& query, cl_mem train, std::size_t t_off, int nt, const MatchOptions& o) {
  std::vector<Match> out;
  if (query.empty()) return out;
  const std::vector<int> r = best2(query, train, t_off, nt);
  for (std::size_t q = 0; q < query.size(); ++q) {
    const Match m{int(q), r[3 * q], r[3 * q + 1], r[3 * q + 2]};
    if (passes(m, o)) out.push_back(m);
  }
  return out;
}

std::vector<Match> OclMatcher::bruteforce(const std::vector<Descriptor>& query, const std::vector<Descriptor>& train, const MatchOptions& o) {
  t_.ensure(k_.context(), train.size() * 32);
  k_.write(t_.get(), 0, train.size() * 32, train.data());
  return bruteforce(query, t_.get(), 0, int(train.size()), o);
}

std::vector<Match> OclMatcher::grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions, const FeatureSet& train,
                                    cl_mem train_desc, std::size_t t_off, int cell, const MatchOptions& o) {
  std::vector<Match> out;
  const std::size_t nq = query.size();
  if (!nq) return out;
  // FeatureGrid's cells (matching.cpp) as CSR: cell = clamp(int(x) / cell, 0, cols - 1), ...
  cell = std::max(1, cell);
  const int cols = std::max(1, (train.width + cell - 1) / cell), rows = std::max(1, (train.height + cell - 1) / cell);
  std::vector<int> start(std::size_t(cols * rows) + 1, 0), idx(train.size());
  std::vector<int> cell_of(train.size());
  for (std::size_t i = 0; i < train.size(); ++i) {
    const int cx = std::clamp(int(train.keypoints[i].x) / cell, 0, cols - 1), cy = std::clamp(int(train.keypoints[i].y) / cell, 0, rows - 1);
    cell_of[i] = cy * cols + cx;
    ++start[std::size_t(cell_of[i]) + 1];
  }
  for (std::size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < train.size(); ++i) idx[std::size_t(fill[std::size_t(cell_of[i])]++)] = int(i);
  cl_context ctx = k_.context();
  q_.ensure(ctx, nq * 32);
  k_.write(q_.get(), 0, nq * 32, query.data());
  pos_.ensure(ctx, nq * 8);
  k_.write(pos_.get(), 0, nq * 8, positions.data());
  cells_.ensure(ctx, start.size() * 4);
  k_.write(cells_.get(), 0, start.size() * 4, start.data());
  idx_.ensure(ctx, idx.size() * 4);
  k_.write(idx_.get(), 0, idx.size() * 4, idx.data());
  out_.ensure(ctx, nq * 12);
  cl_kernel k = k_.get("hoofr_match_grid");
  cl_mem qm = q_.get(), pm = pos_.get(), cm = cells_.get(), im = idx_.get(), om = out_.get();
  set_args(k, qm, cl_int(0), cl_int(nq), pm, train_desc, cl_int(t_off), cm, im, cl_int(cell), cl_int(cols), cl_int(rows), om);
  k_.launch("match_grid", k, nq);
  std::vector<int> r(3 * nq);
  k_.read(om, 0, r.size() * 4, r.data());
  std::vector<Match> all(nq);
  for (std::size_t q = 0; q < nq; ++q) all[q] = Match{int(q), r[3 * q], r[3 * q + 1], r[3 * q + 2]};
  // Host, as match_grid: one query per train keypoint (smallest distance, then lower query).
  std::vector<int> owner(train.size(), -1);
  for (const Match& m : all) {
    if (!passes(m, o)) continue;
    int& ow = owner[std::size_t(m.train)];
    if (ow < 0 || m.distance < all[std::size_t(ow)].distance) ow = m.query;
  }
  for (const Match& m : all)
    if (passes(m, o) && owner[std::size_t(m.train)] == m.query) out.push_back(m);
  return out;
}

std::vector<Match> OclMatcher::grid(const std::vector<Descriptor>& query, const std::vector<cv::Point2f>& positions, const FeatureSet& train,
                                    int cell, const MatchOptions& o) {
  t_.ensure(k_.context(), train.descriptors.size() * 32);
  k_.write(t_.get(), 0, train.descriptors.size() * 32, train.descriptors.data());
  return grid(query, positions, train, t_.get(), 0, cell, o);
}

OclVocabulary::OclVocabulary(Kernels& k, const Vocabulary& voc, const std::filesystem::path& file) : k_(k), voc_(voc) {
  // The node array of the file layout documented in vocabulary.cpp ("ADQVOC1\n", int32 k, depth,
  // node count, word count, then per node a 32-byte centre and uint32 first_child, children,
  // int32 word). Vocabulary::load has already checked the file's hash and tree.
  const std::string s = read_text_file(file);
  std::int32_t hdr[4];
  if (s.size() < 8 + sizeof hdr) throw InputError(file.string(), "a truncated vocabulary", "an ADQVOC1 file");
  std::memcpy(hdr, s.data() + 8, sizeof hdr);
  const std::size_t nodes = std::size_t(std::max(hdr[2], 0));
  if (s.size() < 8 + sizeof hdr + nodes * 44 || nodes == 0) throw InputError(file.string(), "a truncated vocabulary", "its declared nodes");
  std::vector<std::uint32_t> words(nodes * 11);
  std::memcpy(words.data(), s.data() + 8 + sizeof hdr, nodes * 44);
  nodes_.ensure(k_.context(), words.size() * 4);
  k_.write(nodes_.get(), 0, words.size() * 4, words.data());
}

std::vector<std::uint32_t> OclVocabulary::words(const std::vector<Descriptor>& d) {
  std::vector<std::uint32_t> w(d.size());
  if (d.empty()) return w;
  cl_context ctx = k_.context();
  d_.ensure(ctx, d.size() * 32);
  k_.write(d_.get(), 0, d.size() * 32, d.data());
  out_.ensure(ctx, d.size() * 4);
  cl_kernel k = k_.get("hoofr_voc_words");
  cl_mem dm = d_.get(), nm = nodes_.get(), om = out_.get();
  set_args(k, dm, cl_int(0), cl_int(d.size()), nm, om);
  k_.launch("vocabulary_words", k, d.size());
  k_.read(om, 0, w.size() * 4, w.data());
  return w;
}

BowVector OclVocabulary::transform(const std::vector<Descriptor>& d) {
  // Vocabulary::transform's accumulation (sequential, on the host) over the device's words.
  std::map<std::uint32_t, double> acc;
  for (const std::uint32_t w : words(d)) acc[w] += voc_.idf(w);
  double total = 0;
  for (const auto& [w, x] : acc) total += x;
  BowVector out;
  out.reserve(acc.size());
  for (const auto& [w, x] : acc) out.emplace_back(w, float(total > 0 ? x / total : 0));
  return out;
}

void warm_up(Kernels& k, const ExtractorOptions& eo, const std::vector<int>& pairs) {
  // A small textured image through the whole extractor, then each matcher on its output: every
  // kernel runs once, so that lazy work-group compilation is paid here.
  cv::Mat img(240, 320, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  ExtractorOptions o = eo;
  o.nfeatures = 200;
  OclExtractor x(k, o, pairs);
  const FeatureSet f = x.extract(img);
  OclMatcher m(k);
  std::vector<Descriptor> d = f.descriptors;
  if (d.empty()) d.resize(4);
  m.bruteforce(d, d, MatchOptions{});
  std::vector<cv::Point2f> pos(d.size(), cv::Point2f(100, 100));
  FeatureSet t = f;
  if (t.size() == 0) {
    t.width = 320;
    t.height = 240;
  }
  m.grid(d, pos, t, 40, MatchOptions{});
  DevBuf fb;
  std::vector<std::byte> bytes(feature_bytes(f.size()));
  pack_features(f, bytes);
  fb.ensure(k.context(), bytes.size());
  k.write(fb.get(), 0, bytes.size(), bytes.data());
  DevBuf ib;
  ib.ensure(k.context(), img.total());
  k.write(ib.get(), 0, img.total(), img.data);
  m.stereo(fb.get(), int(f.size()), fb.get(), int(f.size()), ib.get(), 0, ib.get(), 0, img.cols, img.rows, 700.0, StereoOptions{});
  // The vocabulary kernel on a one-node tree.
  DevBuf nodes, out;
  std::vector<std::uint32_t> root(11, 0);
  nodes.ensure(k.context(), 44);
  k.write(nodes.get(), 0, 44, root.data());
  out.ensure(k.context(), 4 * d.size());
  cl_kernel vk = k.get("hoofr_voc_words");
  cl_mem dm = fb.get(), nm = nodes.get(), om = out.get();
  adequa::ocl::set_args(vk, dm, cl_int(4 + 4 * f.size()), cl_int(f.size()), nm, om);
  k.launch("vocabulary_words", vk, f.size());
  k.collect();
}

}  // namespace adequa::hoofr::ocl
#endif
