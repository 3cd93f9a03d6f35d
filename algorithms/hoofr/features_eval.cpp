#include "algorithms/hoofr/features_eval.hpp"

#include <fstream>
#include <sstream>

#include <opencv2/core/eigen.hpp>

#include "algorithms/hoofr/slam.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::hoofr {

json FeatureEvalResult::to_json() const {
  return json{{"extractor", extractor},         {"keypoints", {keypoints1, keypoints2}}, {"keypoints_in_common_view", {common1, common2}},
              {"correspondences", correspondences}, {"matches", matches},              {"correct_matches", correct},
              {"repeatability", repeatability},  {"matching_score", matching_score},  {"precision", precision}};
}

Eigen::Matrix3d read_homography(const std::filesystem::path& path) {
  const std::string text = read_text_file(path);
  Eigen::Matrix3d H;
  if (text.find("opencv_storage") != std::string::npos || text.find("%YAML") != std::string::npos) {
    cv::FileStorage fs(path.string(), cv::FileStorage::READ);
    cv::Mat m;
    for (auto it = fs.root().begin(); it != fs.root().end() && m.empty(); ++it) (*it) >> m;
    if (m.rows != 3 || m.cols != 3) throw InputError(path.string(), "no 3x3 matrix", "one 3x3 homography");
    m.convertTo(m, CV_64F);
    cv::cv2eigen(m, H);
    return H;
  }
  std::istringstream in(text);
  for (int i = 0; i < 9; ++i)
    if (!(in >> H(i / 3, i % 3))) throw InputError(path.string(), std::to_string(i) + " numbers", "9 numbers (a 3x3 homography, row by row)");
  std::string rest;
  if (in >> rest) throw InputError(path.string(), "more than 9 values (\"" + rest + "\")", "exactly 9 numbers");
  return H;
}

namespace {
bool map_point(const Eigen::Matrix3d& H, double x, double y, double& u, double& v) {
  const Eigen::Vector3d p = H * Eigen::Vector3d(x, y, 1);
  if (std::abs(p.z()) < 1e-12) return false;
  u = p.x() / p.z();
  v = p.y() / p.z();
  return true;
}
}  // namespace

FeatureEvalResult evaluate_features(const std::string& extractor, const cv::Mat& img1, const cv::Mat& img2, const Eigen::Matrix3d& H,
                                    const ExtractorOptions& opts, const std::vector<int>& pairs, const FeatureEvalOptions& eo) {
  const auto x = make_extractor(extractor, opts, pairs);
  const FeatureSet f1 = x->extract(img1, nullptr), f2 = x->extract(img2, nullptr);
  const Eigen::Matrix3d Hi = H.inverse();
  FeatureEvalResult r;
  r.extractor = extractor;
  r.keypoints1 = f1.size();
  r.keypoints2 = f2.size();
  // Keypoints whose image under H (or H^-1) falls inside the other image: the shared view.
  std::vector<std::size_t> in1, in2;
  std::vector<cv::Point2d> m1(f1.size());
  for (std::size_t i = 0; i < f1.size(); ++i) {
    double u, v;
    if (map_point(H, f1.keypoints[i].x, f1.keypoints[i].y, u, v) && u >= 0 && v >= 0 && u < img2.cols && v < img2.rows) {
      in1.push_back(i);
      m1[i] = {u, v};
    }
  }
  for (std::size_t j = 0; j < f2.size(); ++j) {
    double u, v;
    if (map_point(Hi, f2.keypoints[j].x, f2.keypoints[j].y, u, v) && u >= 0 && v >= 0 && u < img1.cols && v < img1.rows) in2.push_back(j);
  }
  r.common1 = in1.size();
  r.common2 = in2.size();
  const double tol2 = eo.tolerance_px * eo.tolerance_px;
  // Repeatability: one-to-one correspondences (greedy on distance) among the shared keypoints.
  std::vector<std::tuple<double, std::size_t, std::size_t>> close;
  for (std::size_t i : in1)
    for (std::size_t j : in2) {
      const double dx = m1[i].x - f2.keypoints[j].x, dy = m1[i].y - f2.keypoints[j].y, d2 = dx * dx + dy * dy;
      if (d2 <= tol2) close.emplace_back(d2, i, j);
    }
  std::sort(close.begin(), close.end());
  std::vector<char> u1(f1.size(), 0), u2(f2.size(), 0);
  for (const auto& [d, i, j] : close)
    if (!u1[i] && !u2[j]) {
      u1[i] = u2[j] = 1;
      ++r.correspondences;
    }
  const double denom = double(std::max<std::size_t>(1, std::min(in1.size(), in2.size())));
  r.repeatability = double(r.correspondences) / denom;
  // Matching: nearest neighbour with the ratio test; correct when H maps the query onto its
  // match within the tolerance.
  std::vector<Descriptor> q;
  for (std::size_t i : in1) q.push_back(f1.descriptors[i]);
  const std::vector<Match> ms = match_bruteforce(q, f2.descriptors, eo.match);
  r.matches = ms.size();
  for (const Match& m : ms) {
    const std::size_t i = in1[std::size_t(m.query)];
    const double dx = m1[i].x - f2.keypoints[std::size_t(m.train)].x, dy = m1[i].y - f2.keypoints[std::size_t(m.train)].y;
    if (dx * dx + dy * dy <= tol2) ++r.correct;
  }
  r.matching_score = double(r.correct) / denom;
  r.precision = r.matches ? double(r.correct) / double(r.matches) : 0.0;
  return r;
}

}  // namespace adequa::hoofr
