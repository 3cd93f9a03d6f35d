// HOOFR extractor (hoofr.md §2.11 checklist): kernels, budgets, pattern geometry, orientation,
// invariance, octaves, bucketing, pair table, determinism and cpu vs cpu_pool.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "harness/units/thread_pool.hpp"
#include "harness/util/error.hpp"
#include "test_support.hpp"

using namespace adequa::hoofr;

TEST(HoofrKernels, TapsMatchClosedFormAndTable) {
  const auto& k = hessian_kernels();
  auto at = [](const std::array<float, 49>& a, int u, int v) { return a[std::size_t((v + 3) * 7 + (u + 3))]; };
  const double s = 1.2, s2 = s * s, s4 = s2 * s2;
  for (int v = -3; v <= 3; ++v)
    for (int u = -3; u <= 3; ++u) {
      const double g = std::exp(-(u * u + v * v) / (2 * s2)) / (2 * std::numbers::pi * s2);
      EXPECT_NEAR(at(k.gxx, u, v), (u * u - s2) / s4 * g, 1e-7);
      EXPECT_NEAR(at(k.gyy, u, v), (v * v - s2) / s4 * g, 1e-7);
      EXPECT_NEAR(at(k.gxy, u, v), u * v / s4 * g, 1e-7);
    }
  // hoofr.md §2.3 table values (5 decimals).
  EXPECT_NEAR(at(k.gxx, 0, 0), -0.07675, 5e-6);
  EXPECT_NEAR(at(k.gxx, 1, 0), -0.01657, 5e-6);
  EXPECT_NEAR(at(k.gxx, 0, 1), -0.05424, 5e-6);
  EXPECT_NEAR(at(k.gxx, 2, 0), 0.03402, 5e-6);
  EXPECT_NEAR(at(k.gxx, 3, 0), 0.01770, 5e-6);
  EXPECT_NEAR(at(k.gyy, 0, 0), -0.07675, 5e-6);
  EXPECT_NEAR(at(k.gyy, 0, 1), -0.01657, 5e-6);
  EXPECT_NEAR(at(k.gxy, 1, 1), 0.02662, 5e-6);
  EXPECT_NEAR(at(k.gxy, 3, 3), 0.00093, 5e-6);
  for (int t = -3; t <= 3; ++t) {
    EXPECT_EQ(at(k.gxy, t, 0), 0.0f);
    EXPECT_EQ(at(k.gxy, 0, t), 0.0f);
  }
  double sum = 0;
  for (float x : k.gxx) sum += x;
  EXPECT_NEAR(sum, -0.0193, 5e-4);  // not renormalised
}

TEST(HoofrKernels, HessianOfAQuadraticSurface) {
  // I = 40 + a x^2 + b y^2 (within the 7x7 window, no saturation): the correlations pick out the
  // second derivatives (the small offset enters through the taps' -0.0193 sum), so R has the sign
  // of the true determinant 4ab.
  cv::Mat img(21, 21, CV_8UC1);
  auto fill = [&](double a, double b, double c) {
    for (int y = 0; y < 21; ++y)
      for (int x = 0; x < 21; ++x) {
        const double u = x - 10, v = y - 10;
        img.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(40 + a * u * u + b * v * v + c * u * v);
      }
  };
  fill(3.0, 3.0, 0.0);
  EXPECT_GT(hessian_response(img, 10, 10), 0.f);  // a bowl
  fill(3.0, -3.0, 0.0);
  EXPECT_LT(hessian_response(img, 10, 10), 0.f);  // a saddle
}

TEST(HoofrBudget, LevelBudgetsFromSpec) {
  EXPECT_EQ(level_budgets(2000, 1.2, 8), (std::vector<int>{434, 362, 302, 251, 209, 175, 145, 122}));
  EXPECT_EQ(level_budgets(500, 1.2, 8), (std::vector<int>{109, 90, 75, 63, 52, 44, 36, 31}));
}

TEST(HoofrPattern, GeometryRadiiStaggeringOverlap) {
  RetinaPattern p;
  const double radii[6] = {20.00, 14.17, 9.50, 6.00, 3.67, 2.50};
  const double sig[6] = {10.00, 7.08, 4.75, 3.00, 1.83, 1.25};
  for (int ring = 0; ring < 6; ++ring)
    for (int k = 0; k < 8; ++k) {
      const PatternPoint& q = p.at(0, 0, ring * 8 + k);
      EXPECT_NEAR(std::hypot(q.dx, q.dy), radii[ring], 0.01);
      EXPECT_NEAR(q.sigma, sig[ring], 0.01);
      // Odd rings staggered by 22.5 degrees.
      const double expect = 2 * std::numbers::pi * k / 8 + (ring % 2) * std::numbers::pi / 8;
      const double got = std::atan2(q.dy, q.dx);
      EXPECT_NEAR(std::remainder(got - expect, 2 * std::numbers::pi), 0.0, 1e-5);
      // Overlap: neighbours' chord 2 r sin(22.5) is shorter than 2 sigma = r.
      const PatternPoint& n = p.at(0, 0, ring * 8 + (k + 1) % 8);
      EXPECT_LT(std::hypot(q.dx - n.dx, q.dy - n.dy), 2 * q.sigma);
    }
  const PatternPoint& c = p.at(3, 77, 48);
  EXPECT_EQ(c.dx, 0.f);
  EXPECT_EQ(c.dy, 0.f);
  EXPECT_NEAR(p.at(0, 0, 48).sigma, 1.25, 1e-6);
  const int half[8] = {30, 36, 44, 52, 63, 75, 90, 108};
  for (int s = 0; s < 8; ++s) EXPECT_EQ(p.half_size(s), half[s]) << "scale " << s;
}

TEST(HoofrPattern, RotationBy32BinsMapsPointKOntoKPlusOne) {
  RetinaPattern p;
  for (int s = 0; s < kScales; ++s)
    for (int o = 0; o < kOrientations; o += 17)
      for (int ring = 0; ring < 6; ++ring)
        for (int k = 0; k < 8; ++k) {
          const PatternPoint& a = p.at(s, (o + 32) % 256, ring * 8 + k);
          const PatternPoint& b = p.at(s, o, ring * 8 + (k + 1) % 8);
          EXPECT_NEAR(a.dx, b.dx, 1e-3);
          EXPECT_NEAR(a.dy, b.dy, 1e-3);
        }
}

TEST(HoofrPattern, OrientationPairsAreLongSymmetricPairs) {
  const auto& op = orientation_pairs();
  ASSERT_EQ(op.size(), 40u);
  RetinaPattern p;
  for (const auto& [a, b] : op) {
    EXPECT_EQ(a / 8, b / 8);
    EXPECT_LT(a / 8, 5);
    const PatternPoint &pa = p.at(0, 0, a), &pb = p.at(0, 0, b);
    const double r = RetinaPattern::radius(a) * kPatternScale;
    EXPECT_NEAR(std::hypot(pa.dx - pb.dx, pa.dy - pb.dy), 2 * r * std::sin(67.5 * std::numbers::pi / 180), 1e-3);
  }
  EXPECT_EQ(pair_points(pair_index(48, 47)), std::make_pair(48, 47));
  EXPECT_EQ(pair_points(0), std::make_pair(1, 0));
  EXPECT_EQ(pair_index(48, 47), kCandidatePairs - 1);
}

namespace {
HoofrExtractor make(ExtractorOptions o = {}) { return HoofrExtractor(o, default_pairs()); }
}  // namespace

TEST(HoofrPairs, ShippedTableAndRandomRule) {
  const auto& p = default_pairs();
  ASSERT_EQ(p.size(), 256u);
  EXPECT_EQ(std::set<int>(p.begin(), p.end()).size(), 256u);
  for (int x : p) EXPECT_TRUE(x >= 0 && x < kCandidatePairs);
  const auto r1 = random_pairs(7), r2 = random_pairs(7), r3 = random_pairs(8);
  EXPECT_EQ(r1, r2);
  EXPECT_NE(r1, r3);
  EXPECT_EQ(std::set<int>(r1.begin(), r1.end()).size(), 256u);
}

TEST(HoofrPairs, GreedySelectionIsBalancedAndDecorrelated) {
  // Keypoint bits of real images: the learnt set must be more balanced and less correlated than
  // a random set on the same data.
  std::vector<cv::Mat> imgs;
  for (unsigned s = 0; s < 4; ++s) imgs.push_back(adequa::hoofr::test::random_texture(480, 360, 100 + s));
  ExtractorOptions o;
  o.nfeatures = 800;
  // collect via the extractor's own functions
  const HoofrExtractor x(o, random_pairs(0));
  TestMatrix m;
  std::vector<std::vector<std::uint8_t>> rows;
  for (const cv::Mat& im : imgs) {
    cv::Mat I;
    cv::integral(im, I, CV_32S);
    for (const Corner& c : x.detect(x.build_pyramid(im))) {
      if (!x.inside_border(c.x, c.y, c.octave, im.cols, im.rows)) continue;
      std::vector<std::uint8_t> b;
      x.all_tests(I, c.x, c.y, c.octave, x.orientation(I, c.x, c.y, c.octave), b);
      rows.push_back(b);
    }
  }
  ASSERT_GT(rows.size(), 500u);
  m.reset(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (int k = 0; k < kCandidatePairs; ++k)
      if (rows[r][std::size_t(k)]) m.set(r, k);
  const PairLearning l = learn_pairs(m);
  const PairLearning rnd = pair_statistics(m, random_pairs(1));
  ASSERT_EQ(l.pairs.size(), 256u);
  EXPECT_EQ(std::set<int>(l.pairs.begin(), l.pairs.end()).size(), 256u);
  EXPECT_LT(l.mean_imbalance, rnd.mean_imbalance);
  EXPECT_LT(l.max_correlation, l.threshold + 1e-12);
  EXPECT_EQ(learn_pairs(m).pairs, l.pairs);  // deterministic
}

TEST(HoofrExtract, OrientationShiftsBy64BinsUnderA90DegreeRotation) {
  const cv::Mat img = adequa::hoofr::test::random_texture(301, 301, 5);
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_90_CLOCKWISE);  // (x, y) -> (H-1-y, x)
  const HoofrExtractor x = make();
  cv::Mat I1, I2;
  cv::integral(img, I1, CV_32S);
  cv::integral(rot, I2, CV_32S);
  int agree = 0, total = 0, close_desc = 0;
  for (int y = 120; y <= 180; y += 6)
    for (int xx = 120; xx <= 180; xx += 6) {
      const float rx = float(300 - y), ry = float(xx);
      const int o1 = x.orientation(I1, float(xx), float(y), 0), o2 = x.orientation(I2, rx, ry, 0);
      const int d = ((o2 - o1 - 64) % 256 + 256 + 128) % 256 - 128;
      ++total;
      if (std::abs(d) <= 1) ++agree;
      // Descriptor after orientation normalisation: within a few bits.
      std::vector<Corner> c1{{float(xx), float(y), 0, 0}}, c2{{rx, ry, 0, 0}};
      Keypoint k1, k2;
      Descriptor d1, d2;
      x.describe(I1, c1, 0, 1, &k1, &d1);
      x.describe(I2, c2, 0, 1, &k2, &d2);
      if (hamming(d1, d2) <= 12) ++close_desc;
    }
  EXPECT_GE(agree, total * 9 / 10) << agree << "/" << total;
  EXPECT_GE(close_desc, total * 8 / 10) << close_desc << "/" << total;
}

TEST(HoofrExtract, RotatedPatchKeepsDescriptorsClose) {
  // An arbitrary rotation (37 degrees, bilinear): corresponding keypoints keep close descriptors.
  const cv::Mat img = adequa::hoofr::test::random_texture(400, 400, 9);
  const cv::Point2f c(199.5f, 199.5f);
  const cv::Mat M = cv::getRotationMatrix2D(c, 37.0, 1.0);
  cv::Mat rot;
  cv::warpAffine(img, rot, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  const HoofrExtractor x = make();
  cv::Mat I1, I2;
  cv::integral(img, I1, CV_32S);
  cv::integral(rot, I2, CV_32S);
  int close = 0, total = 0;
  for (int y = 150; y <= 250; y += 10)
    for (int xx = 150; xx <= 250; xx += 10) {
      const double u = M.at<double>(0, 0) * xx + M.at<double>(0, 1) * y + M.at<double>(0, 2);
      const double v = M.at<double>(1, 0) * xx + M.at<double>(1, 1) * y + M.at<double>(1, 2);
      std::vector<Corner> c1{{float(xx), float(y), 0, 0}}, c2{{float(u), float(v), 0, 0}};
      Keypoint k1, k2;
      Descriptor d1, d2;
      x.describe(I1, c1, 0, 1, &k1, &d1);
      x.describe(I2, c2, 0, 1, &k2, &d2);
      ++total;
      if (hamming(d1, d2) <= 40) ++close;
    }
  EXPECT_GE(close, total * 3 / 4) << close << "/" << total;
}

TEST(HoofrExtract, OctavesFollowA12Scaling) {
  // Up-scaling the image by 1.2 moves corresponding keypoints one octave up.
  const cv::Mat img = adequa::hoofr::test::random_texture(520, 400, 21);
  cv::Mat up;
  cv::resize(img, up, cv::Size(), 1.2, 1.2, cv::INTER_LINEAR);
  const HoofrExtractor x = make();
  const FeatureSet a = x.extract(img), b = x.extract(up);
  int pairs = 0, shifted = 0, close = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a.keypoints[i].octave > 5) continue;
    for (std::size_t j = 0; j < b.size(); ++j)
      if (std::hypot(a.keypoints[i].x * 1.2f - b.keypoints[j].x, a.keypoints[i].y * 1.2f - b.keypoints[j].y) < 1.5f * std::pow(1.2f, float(b.keypoints[j].octave)) &&
          b.keypoints[j].octave == a.keypoints[i].octave + 1) {
        ++shifted;
        if (hamming(a.descriptors[i], b.descriptors[j]) <= 60) ++close;
        break;
      }
    ++pairs;
  }
  EXPECT_GT(shifted, pairs / 5) << shifted << "/" << pairs;
  EXPECT_GT(close, shifted / 2) << close << "/" << shifted;
}

TEST(HoofrExtract, KittiFrameBudgetsBordersDeterminismAndPool) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  const cv::Mat img = cv::imread((adequa::hoofr::test::kitti_sample() / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(img.cols, 1241);
  const HoofrExtractor x = make();
  const FeatureSet f = x.extract(img);
  EXPECT_GT(f.size(), 1000u);
  EXPECT_LE(f.size(), 2000u);
  std::array<int, 8> per{};
  const auto budget = level_budgets(2000, 1.2, 8);
  for (const Keypoint& k : f.keypoints) {
    ++per[k.octave];
    EXPECT_TRUE(x.inside_border(k.x, k.y, k.octave, img.cols, img.rows));
  }
  for (int l = 0; l < 8; ++l) EXPECT_LE(per[std::size_t(l)], budget[std::size_t(l)]);
  EXPECT_EQ(per[0], budget[0]);  // level 0 fills its budget on a KITTI frame
  adequa::ThreadPool pool(2);
  const FeatureSet g = x.extract(img, &pool);
  ASSERT_EQ(g.size(), f.size());
  EXPECT_EQ(0, std::memcmp(g.keypoints.data(), f.keypoints.data(), f.size() * sizeof(Keypoint)));
  EXPECT_EQ(0, std::memcmp(g.descriptors.data(), f.descriptors.data(), f.size() * sizeof(Descriptor)));
}

TEST(HoofrExtract, BucketingCapsCells) {
  const cv::Mat img = adequa::hoofr::test::random_texture(1226, 370, 3);
  ExtractorOptions o;
  o.bucketing = true;
  o.nlevels = 1;
  o.fast_threshold = 7;
  const HoofrExtractor x = make(o);
  const auto corners = x.detect(x.build_pyramid(img));
  EXPECT_LE(corners.size(), 3360u);
  EXPECT_GT(corners.size(), 1000u);
  std::map<int, int> cells;
  const double cw = (1226 - 62) / 24.0, ch = (370 - 62) / 14.0;
  for (const Corner& c : corners) ++cells[int((c.y - 31) / ch) * 24 + int((c.x - 31) / cw)];
  for (const auto& [cell, n] : cells) EXPECT_LE(n, 10) << "cell " << cell;
}

TEST(HoofrExtract, RejectsNonGreyImages) {
  const HoofrExtractor x = make();
  EXPECT_THROW(x.extract(cv::Mat(100, 100, CV_8UC3)), adequa::InputError);
  EXPECT_THROW(x.extract(cv::Mat()), adequa::InputError);
  EXPECT_THROW(HoofrExtractor(ExtractorOptions{}, std::vector<int>(10, 0)), adequa::InputError);
}

// Pins the extractor's exact output (keypoints and descriptors, byte for byte) on fixed images,
// so that speed work cannot change what it computes: the OpenCL extractor is written against
// these semantics. The hashes were taken before any optimisation, from the scalar reference.
// They depend on OpenCV 4.6's FAST and bilinear resize (Debian 12); a different OpenCV may
// legitimately change them.
TEST(HoofrExtract, PinnedOutputOnFixedImages) {
  using adequa::hoofr::test::feature_hash;
  const cv::Mat img = adequa::hoofr::test::pinned_texture(1241, 376, 7);
  const HoofrExtractor x = make();
  const FeatureSet f = x.extract(img);
  EXPECT_EQ(f.size(), 1999u);
  EXPECT_EQ(feature_hash(f), "4ad53b0ce7f9020e");
  adequa::ThreadPool pool(2);
  EXPECT_EQ(feature_hash(x.extract(img, &pool)), "4ad53b0ce7f9020e");
  ExtractorOptions ob;
  ob.bucketing = true;
  ob.fast_threshold = 7;
  const FeatureSet fb = make(ob).extract(img);
  EXPECT_EQ(fb.size(), 15637u);
  EXPECT_EQ(feature_hash(fb), "4339159bf3efbc0f");
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  const cv::Mat k = cv::imread((adequa::hoofr::test::kitti_sample() / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
  const FeatureSet fk = x.extract(k);
  EXPECT_EQ(fk.size(), 1998u);
  EXPECT_EQ(feature_hash(fk), "c4ffcd1c27aaf33f");
}
