// Matching and geometry: Hamming distance and the ratio test, grid-restricted search, stereo
// matching and triangulation, PnP on a synthetic scene, bag-of-words place recognition and the
// pose graph.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/loop.hpp"
#include "algorithms/hoofr/matching.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/pose_graph.hpp"
#include "algorithms/hoofr/tracker.hpp"
#include "algorithms/hoofr/vocabulary.hpp"
#include "harness/units/thread_pool.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "test_support.hpp"

using namespace adequa::hoofr;

namespace {
Descriptor random_descriptor(std::mt19937_64& g) {
  Descriptor d;
  for (auto& b : d.bits) b = std::uint8_t(g());
  return d;
}
Descriptor flip(Descriptor d, int nbits, std::mt19937_64& g) {
  std::set<int> done;
  while (int(done.size()) < nbits) {
    const int k = int(g() % 256);
    if (done.insert(k).second) d.bits[std::size_t(k / 8)] ^= std::uint8_t(1u << (k % 8));
  }
  return d;
}
Camera kitti_camera() { return Camera{718.856, 718.856, 607.1928, 185.2157, 386.1448 / 718.856}; }
}  // namespace

TEST(HoofrMatch, HammingDistanceAndBitPacking) {
  Descriptor a, b;
  EXPECT_EQ(hamming(a, b), 0);
  b.set_bit(0);
  b.set_bit(255);
  b.set_bit(100);
  EXPECT_EQ(hamming(a, b), 3);
  EXPECT_TRUE(b.bit(100));
  EXPECT_EQ(b.bits[12], 1u << 4);  // bit 100 = bit 4 of byte 12, least significant first
  for (auto& x : a.bits) x = 0xff;
  EXPECT_EQ(hamming(a, Descriptor{}), 256);
}

TEST(HoofrMatch, RatioTestKeepsDistinctiveMatchesOnly) {
  std::mt19937_64 g(3);
  std::vector<Descriptor> train;
  for (int i = 0; i < 200; ++i) train.push_back(random_descriptor(g));
  std::vector<Descriptor> query;
  query.push_back(flip(train[10], 20, g));   // clear match
  query.push_back(random_descriptor(g));     // no match (d1 ~ 100)
  Descriptor amb = flip(train[20], 30, g);   // ambiguous: train[21] made as close
  train[21] = flip(amb, 31, g);
  query.push_back(amb);
  const auto m = match_bruteforce(query, train, MatchOptions{});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].query, 0);
  EXPECT_EQ(m[0].train, 10);
  EXPECT_EQ(m[0].distance, 20);
  adequa::ThreadPool pool(2);
  const auto mp = match_bruteforce(query, train, MatchOptions{}, &pool);
  ASSERT_EQ(mp.size(), 1u);
  EXPECT_EQ(mp[0].train, 10);
}

TEST(HoofrMatch, GridSearchOnlyLooksInNeighbouringCells) {
  std::mt19937_64 g(4);
  FeatureSet train;
  train.width = 400;
  train.height = 300;
  for (int i = 0; i < 50; ++i) {
    train.keypoints.push_back(Keypoint{float(20 + (i % 10) * 38), float(20 + (i / 10) * 55), 1, 0, 0, 0});
    train.descriptors.push_back(random_descriptor(g));
  }
  FeatureGrid grid(train.keypoints, 400, 300, 40);
  std::vector<Descriptor> q{flip(train.descriptors[12], 10, g), flip(train.descriptors[12], 10, g)};
  std::vector<cv::Point2f> pos{{train.keypoints[12].x + 5, train.keypoints[12].y}, {390, 290}};
  const auto m = match_grid(q, pos, train, grid, MatchOptions{});
  ASSERT_EQ(m.size(), 1u);  // the second query is predicted far from its descriptor's keypoint
  EXPECT_EQ(m[0].query, 0);
  EXPECT_EQ(m[0].train, 12);
}

TEST(HoofrStereo, TriangulationAgainstKnownDepth) {
  const Camera cam = kitti_camera();
  for (double z : {2.0, 10.0, 35.0}) {
    const Eigen::Vector3d X(1.5, -0.4, z);
    const double xl = cam.fx * X.x() / z + cam.cx, y = cam.fy * X.y() / z + cam.cy;
    const double xr = cam.fx * (X.x() - cam.baseline) / z + cam.cx;
    const Eigen::Vector3d T = triangulate(cam, xl, y, xl - xr);
    EXPECT_NEAR((T - X).norm(), 0.0, 1e-9);
  }
}

TEST(HoofrStereo, ShiftedImageGivesItsDisparityWithSubpixelRefinement) {
  const cv::Mat left = adequa::hoofr::test::random_texture(640, 360, 11);
  cv::Mat right;
  // The right view of a fronto-parallel plane: the image moved 12.5 px to the left.
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, -12.5, 0, 1, 0);
  cv::warpAffine(left, right, M, left.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const FeatureSet fl = x.extract(left), fr = x.extract(right);
  const auto m = match_stereo(fl, fr, left, right, 718.856, StereoOptions{});
  ASSERT_GT(m.size(), 200u);
  int good = 0;
  for (const StereoMatch& s : m)
    if (std::abs(s.disparity - 12.5) < 0.3) ++good;
  EXPECT_GT(good, int(m.size()) * 8 / 10) << good << "/" << m.size();
  adequa::ThreadPool pool(2);
  const auto mp = match_stereo(fl, fr, left, right, 718.856, StereoOptions{}, &pool);
  ASSERT_EQ(mp.size(), m.size());
  for (std::size_t i = 0; i < m.size(); ++i) EXPECT_EQ(mp[i].disparity, m[i].disparity);
}

TEST(HoofrStereo, KittiPairIsConsistentWithTheBaseline) {
  if (!adequa::hoofr::test::have_kitti()) GTEST_SKIP() << "shared KITTI sample absent";
  const auto root = adequa::hoofr::test::kitti_sample();
  const cv::Mat l = cv::imread((root / "image_0/000000.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat r = cv::imread((root / "image_1/000000.png").string(), cv::IMREAD_GRAYSCALE);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  const FeatureSet fl = x.extract(l), fr = x.extract(r);
  const Camera cam = kitti_camera();
  const auto m = match_stereo(fl, fr, l, r, cam.fx, StereoOptions{});
  ASSERT_GT(m.size(), 300u);
  // Each triangulated point, projected into the right camera (baseline b to the right), lands on
  // its right keypoint; disparities average about 17 px on matched corners (hoofr.md §8).
  std::vector<double> d;
  int consistent = 0;
  for (const StereoMatch& s : m) {
    const Keypoint& kl = fl.keypoints[std::size_t(s.left)];
    const Keypoint& kr = fr.keypoints[std::size_t(s.right)];
    const Eigen::Vector3d X = triangulate(cam, kl.x, kl.y, s.disparity);
    const double xr = cam.fx * (X.x() - cam.baseline) / X.z() + cam.cx;
    const double tol = 1.5 * std::pow(1.2, kl.octave);
    if (std::abs(xr - kr.x) < tol && std::abs(kr.y - kl.y) <= 2.0 * std::pow(1.2, kl.octave)) ++consistent;
    d.push_back(s.disparity);
  }
  std::sort(d.begin(), d.end());
  EXPECT_GT(consistent, int(m.size()) * 9 / 10) << consistent << "/" << m.size();
  EXPECT_GT(d[d.size() / 2], 5.0);
  EXPECT_LT(d[d.size() / 2], 40.0);
}

TEST(HoofrPnp, RecoversTheCameraOfASyntheticSceneWithOutliers) {
  const Camera cam = kitti_camera();
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> U(-10, 10), Z(5, 40), N(-0.5, 0.5);
  Eigen::Isometry3d twc = Eigen::Isometry3d::Identity();
  twc.linear() = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  twc.translation() = Eigen::Vector3d(0.3, -0.1, 1.7);
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d Xw(U(g), U(g) * 0.3, Z(g));
    const Eigen::Vector3d c = twc.inverse() * Xw;
    if (c.z() < 1) continue;
    double u = cam.fx * c.x() / c.z() + cam.cx + N(g), v = cam.fy * c.y() / c.z() + cam.cy + N(g);
    if (i % 5 == 0) {  // 20 % outliers
      u += 80;
      v -= 50;
    }
    obj.emplace_back(float(Xw.x()), float(Xw.y()), float(Xw.z()));
    img.emplace_back(float(u), float(v));
  }
  const PnpOutcome r = pnp_ransac(cam, obj, img, TrackerOptions{});
  ASSERT_TRUE(r.ok);
  EXPECT_LT((r.pose.translation() - twc.translation()).norm(), 0.05);
  EXPECT_LT(Eigen::AngleAxisd(r.pose.linear().transpose() * twc.linear()).angle(), 0.005);
  EXPECT_GT(r.inliers, int(obj.size()) * 7 / 10);
}

TEST(HoofrVocabulary, ScoringFindsTheRightPlaceAmongDistractors) {
  const Vocabulary voc = Vocabulary::load(default_vocabulary_path());
  EXPECT_GT(voc.words(), 1000u);
  const HoofrExtractor x(ExtractorOptions{}, default_pairs());
  BowDatabase db;
  std::vector<cv::Mat> places;
  for (unsigned s = 0; s < 12; ++s) places.push_back(adequa::hoofr::test::random_texture(640, 360, 500 + s));
  for (int i = 0; i < int(places.size()); ++i) db.add(i, voc.transform(x.extract(places[std::size_t(i)]).descriptors));
  // A revisit of place 7: shifted, slightly rotated and with noise.
  cv::Mat view;
  const cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(320, 180), 4.0, 1.0) + (cv::Mat_<double>(2, 3) << 0, 0, 9, 0, 0, -6);
  cv::warpAffine(places[7], view, M, places[7].size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  cv::Mat noise(view.size(), CV_8UC1);
  cv::randn(noise, 0, 4);
  view += noise;
  const BowVector q = voc.transform(x.extract(view).descriptors);
  const auto scores = db.query(q);
  int best = -1;
  double bs = -1, second = -1;
  for (const auto& [id, s] : scores) {
    EXPECT_NEAR(s, bow_score(q, *db.get(id)), 1e-6);
    if (s > bs) {
      second = bs;
      bs = s;
      best = id;
    } else if (s > second) {
      second = s;
    }
  }
  EXPECT_EQ(best, 7);
  EXPECT_GT(bs, 1.2 * second);
  EXPECT_NEAR(bow_score(q, q), 1.0, 1e-5);
}

TEST(HoofrVocabulary, TrainSaveLoadRoundTripAndCorruptFiles) {
  std::mt19937_64 g(9);
  std::vector<std::vector<Descriptor>> docs(6);
  for (auto& d : docs)
    for (int i = 0; i < 300; ++i) d.push_back(random_descriptor(g));
  VocabularyOptions o;
  o.branching = 4;
  o.depth = 3;
  const Vocabulary v = Vocabulary::train(docs, o);
  EXPECT_GT(v.words(), 30u);
  EXPECT_LE(v.words(), 64u);
  const auto dir = std::filesystem::temp_directory_path() / ("hoofr_voc_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  v.save(dir / "v.bin");
  const Vocabulary w = Vocabulary::load(dir / "v.bin");
  EXPECT_EQ(w.words(), v.words());
  for (const auto& d : docs[2]) EXPECT_EQ(w.word(d), v.word(d));
  std::string bytes = adequa::read_text_file(dir / "v.bin");
  bytes[100] ^= 0x5a;
  adequa::write_file_atomic(dir / "bad.bin", bytes);
  EXPECT_THROW(Vocabulary::load(dir / "bad.bin"), adequa::InputError);
  adequa::write_file_atomic(dir / "short.bin", bytes.substr(0, 20));
  EXPECT_THROW(Vocabulary::load(dir / "short.bin"), adequa::InputError);
  EXPECT_THROW(Vocabulary::load(dir / "missing.bin"), adequa::InputError);
  std::filesystem::remove_all(dir);
}

TEST(HoofrPoseGraph, OptimisationReducesAKnownLoopError) {
  // A square loop of 40 poses; odometry has a small rotation bias so the chain drifts; a loop
  // edge says the last pose equals the first.
  const int n = 40;
  std::vector<Eigen::Isometry3d> truth(n), est(n);
  std::vector<PoseGraphEdge> edges;
  for (int i = 0; i < n; ++i) {
    truth[std::size_t(i)] = Eigen::Isometry3d::Identity();
    truth[std::size_t(i)].linear() = Eigen::AngleAxisd(2 * std::numbers::pi * i / n, Eigen::Vector3d::UnitY()).toRotationMatrix();
    truth[std::size_t(i)].translation() = Eigen::Vector3d(10 * std::sin(2 * std::numbers::pi * i / n), 0, 10 * std::cos(2 * std::numbers::pi * i / n));
  }
  est[0] = truth[0];
  for (int i = 1; i < n; ++i) {
    Eigen::Isometry3d z = truth[std::size_t(i - 1)].inverse() * truth[std::size_t(i)];
    Eigen::Isometry3d bias = Eigen::Isometry3d::Identity();
    bias.linear() = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
    z = z * bias;
    edges.push_back({i - 1, i, z, 1.0, false});
    est[std::size_t(i)] = est[std::size_t(i - 1)] * z;
  }
  edges.push_back({0, n - 1, truth[0].inverse() * truth[std::size_t(n - 1)], 1.0, true});
  auto err = [&](const std::vector<Eigen::Isometry3d>& p) {
    double e = 0;
    for (int i = 0; i < n; ++i) e = std::max(e, (p[std::size_t(i)].translation() - truth[std::size_t(i)].translation()).norm());
    return e;
  };
  const double before = err(est);
  const double loop_before = edge_residual(est[0], est[std::size_t(n - 1)], edges.back().z).norm();
  const PoseGraphSummary s = optimise_pose_graph(est, edges);
  const double after = err(est);
  EXPECT_GT(before, 1.0);
  EXPECT_LT(after, before / 3) << before << " -> " << after;
  EXPECT_LT(edge_residual(est[0], est[std::size_t(n - 1)], edges.back().z).norm(), loop_before / 5);
  EXPECT_LT(s.final_cost, s.initial_cost);
  EXPECT_EQ(est[0].translation(), truth[0].translation());  // first vertex fixed
  std::vector<PoseGraphEdge> bad{{0, 99, Eigen::Isometry3d::Identity(), 1, false}};
  EXPECT_THROW(optimise_pose_graph(est, bad), adequa::InputError);
}
