#include "algorithms/hoofr/training.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "algorithms/hoofr/slam.hpp"
#include "harness/data/io.hpp"
#include "harness/util/error.hpp"
#include "harness/util/hash.hpp"

namespace adequa::hoofr {

namespace {
constexpr int kMinTrainingSide = 64;
}  // namespace

std::vector<cv::Mat> load_training_images(const std::vector<std::filesystem::path>& files, bool augment) {
  std::vector<cv::Mat> out;
  for (const auto& f : files) {
    cv::Mat im = read_image_checked(f, cv::IMREAD_GRAYSCALE);
    if (im.empty()) throw InputError(f.string(), "a file OpenCV cannot read as an image", "a PNG or JPEG image");
    // The pyramid and the descriptor pattern need room: a 1x1 image reached an OpenCV assertion.
    if (im.cols < kMinTrainingSide || im.rows < kMinTrainingSide)
      throw InputError(f.string(), fmt::format("an image of {}x{} pixels", im.cols, im.rows),
                       fmt::format("a training image of at least {}x{} pixels", kMinTrainingSide, kMinTrainingSide));
    out.push_back(im);
    if (!augment) continue;
    for (int code : {cv::ROTATE_90_CLOCKWISE, cv::ROTATE_180, cv::ROTATE_90_COUNTERCLOCKWISE}) {
      cv::Mat r;
      cv::rotate(im, r, code);
      out.push_back(r);
    }
    for (double deg : {30.0, 60.0}) {
      cv::Mat r;
      const cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(float(im.cols) / 2, float(im.rows) / 2), deg, 1.0);
      cv::warpAffine(im, r, M, im.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
      out.push_back(r);
    }
    cv::Mat s;
    cv::resize(im, s, cv::Size(), 1 / 1.2, 1 / 1.2, cv::INTER_LINEAR);
    out.push_back(s);
  }
  return out;
}

TestMatrix collect_tests(const std::vector<cv::Mat>& images, const ExtractorOptions& opts) {
  const HoofrExtractor x(opts, random_pairs(0));  // the table is not used by all_tests
  struct Row {
    std::size_t image;
    Corner c;
  };
  std::vector<Row> rows;
  for (std::size_t i = 0; i < images.size(); ++i)
    for (const Corner& c : x.detect(x.build_pyramid(images[i])))
      if (x.inside_border(c.x, c.y, c.octave, images[i].cols, images[i].rows)) rows.push_back({i, c});
  TestMatrix m;
  m.reset(rows.size());
  std::vector<std::uint8_t> bits;
  cv::Mat integral;
  std::size_t current = std::size_t(-1);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (rows[r].image != current) {
      current = rows[r].image;
      cv::integral(images[current], integral, CV_32S);
    }
    const Corner& c = rows[r].c;
    x.all_tests(integral, c.x, c.y, c.octave, x.orientation(integral, c.x, c.y, c.octave), bits);
    for (int k = 0; k < kCandidatePairs; ++k)
      if (bits[std::size_t(k)]) m.set(r, k);
  }
  return m;
}

PairTableResult learn_pair_table(const std::vector<std::filesystem::path>& files, const ExtractorOptions& opts, bool augment) {
  const auto images = load_training_images(files, augment);
  const TestMatrix m = collect_tests(images, opts);
  PairTableResult r;
  r.learnt = learn_pairs(m);
  r.random = pair_statistics(m, random_pairs(20161204));
  json imgs = json::array();
  for (const auto& f : files) imgs.push_back({{"file", f.filename().string()}, {"hash", file_hash(f)}});
  r.file = {{"format", "adequa.hoofr_pairs/1"},
            {"pairs", r.learnt.pairs},
            {"threshold", r.learnt.threshold},
            {"statistics",
             {{"keypoints", m.rows},
              {"mean_imbalance", r.learnt.mean_imbalance},
              {"max_correlation", r.learnt.max_correlation},
              {"random_table_seed", 20161204},
              {"random_mean_imbalance", r.random.mean_imbalance},
              {"random_max_correlation", r.random.max_correlation}}},
            {"manifest",
             {{"method", "hoofr.md §2.6.3: balance order, greedy decorrelation from t = 0.7, +0.05 relaxation"},
              {"images", imgs},
              {"augment", augment ? "rot90, rot180, rot270, rot30, rot60 (bilinear, reflect-101), scale 1/1.2" : "none"},
              {"detector",
               {{"nfeatures", opts.nfeatures},
                {"scale_factor", opts.scale_factor},
                {"nlevels", opts.nlevels},
                {"edge_threshold", opts.edge_threshold},
                {"fast_threshold", opts.fast_threshold},
                {"score", "hessian"}}},
              {"tool", "adequa hoofr learn-pairs (adequa 0.1.0)"}}}};
  return r;
}

Vocabulary train_vocabulary(const std::vector<cv::Mat>& images, const ExtractorOptions& opts, const std::vector<int>& pairs,
                            const VocabularyOptions& vopts, const std::string& extractor) {
  const auto x = make_extractor(extractor, opts, pairs);
  std::vector<std::vector<Descriptor>> docs;
  for (const cv::Mat& im : images) docs.push_back(x->extract(im, nullptr).descriptors);
  return Vocabulary::train(docs, vopts);
}

}  // namespace adequa::hoofr
