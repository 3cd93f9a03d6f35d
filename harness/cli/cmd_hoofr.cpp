// `adequa hoofr learn-pairs`, `adequa hoofr train-vocabulary` (the HOOFR data files) and
// `adequa features eval` (HOOFR and ORB side by side on an image pair with a homography).
#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>

#include "algorithms/hoofr/features_eval.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/training.hpp"
#include "harness/data/io.hpp"
#include "harness/cli/command.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/outdir.hpp"

namespace {
using namespace adequa;

std::vector<std::filesystem::path> image_list(const std::vector<std::string>& images, const std::string& list) {
  std::vector<std::filesystem::path> out(images.begin(), images.end());
  if (!list.empty()) {
    // A list file: one image path a line, relative to the list's folder; '#' starts a comment.
    const std::filesystem::path base = std::filesystem::path(list).parent_path();
    std::istringstream in(read_text_file(list));
    std::string line;
    while (std::getline(in, line)) {
      if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
      while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
      if (line.empty()) continue;
      std::filesystem::path p(line);
      out.push_back(p.is_absolute() ? p : base / p);
    }
  }
  if (out.empty()) throw InputError("--images / --list", "no images", "at least one training image");
  return out;
}

void hoofr_commands(CLI::App& app) {
  CLI::App* h = cli::subcommand(app, "hoofr", "HOOFR extractor data: descriptor pairs and vocabulary");

  {
    auto* c = h->add_subcommand("learn-pairs", "Learn the 256 descriptor pairs (hoofr.md §2.6.3) from training images");
    auto images = std::make_shared<std::vector<std::string>>();
    auto list = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto no_augment = std::make_shared<bool>(false);
    auto as_json = std::make_shared<bool>(false);
    c->add_option("--images", *images, "Training images");
    c->add_option("--list", *list, "File listing training images, one a line");
    c->add_option("--out", *out, "Pair table to write (JSON)")->required();
    c->add_flag("--no-augment", *no_augment, "Do not add rotated and scaled copies");
    c->add_flag("--json", *as_json, "Print the statistics as JSON");
    c->callback([=] {
      *out = check_output_file(*out).string();
      const auto files = image_list(*images, *list);
      const auto r = hoofr::learn_pair_table(files, hoofr::ExtractorOptions{}, !*no_augment);
      write_file_atomic(*out, dump_pretty(r.file));
      if (*as_json)
        cli::print_json(r.file["statistics"]);
      else
        fmt::print("{} keypoints; threshold {:.2f}; mean |mu-0.5| {:.4f} (random {:.4f}); max |rho| {:.3f} (random {:.3f}); wrote {}\n",
                   r.learnt.keypoints, r.learnt.threshold, r.learnt.mean_imbalance, r.random.mean_imbalance, r.learnt.max_correlation,
                   r.random.max_correlation, *out);
    });
  }
  {
    auto* c = h->add_subcommand("train-vocabulary", "Train the k-majority bag-of-words vocabulary (hoofr.md §3.6)");
    auto images = std::make_shared<std::vector<std::string>>();
    auto list = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto pairs = std::make_shared<std::string>();
    auto extractor = std::make_shared<std::string>("hoofr");
    auto vo = std::make_shared<hoofr::VocabularyOptions>();
    auto augment = std::make_shared<bool>(false);
    auto as_json = std::make_shared<bool>(false);
    c->add_option("--images", *images, "Training images");
    c->add_option("--list", *list, "File listing training images, one a line");
    c->add_option("--out", *out, "Vocabulary file to write")->required();
    c->add_option("--pairs", *pairs, "Pair table (default: the shipped one)");
    c->add_option("--extractor", *extractor, "hoofr or orb")->check(CLI::IsMember({"hoofr", "orb"}));
    c->add_option("--k", vo->branching, "Branching factor")->check(CLI::Range(2, 64));
    c->add_option("--depth", vo->depth, "Depth")->check(CLI::Range(1, 8));
    c->add_option("--seed", vo->seed, "Seed of the k-majority initialisation");
    c->add_flag("--augment", *augment, "Add rotated and scaled copies of each image");
    c->add_flag("--json", *as_json, "Print the result as JSON");
    c->callback([=] {
      *out = check_output_file(*out).string();
      const auto files = image_list(*images, *list);
      const auto p = pairs->empty() ? hoofr::default_pairs() : hoofr::load_pairs(*pairs);
      const auto imgs = hoofr::load_training_images(files, *augment);
      const auto voc = hoofr::train_vocabulary(imgs, hoofr::ExtractorOptions{}, p, *vo, *extractor);
      voc.save(*out);
      json files_j = json::array();
      for (const auto& f : files) files_j.push_back(f.filename().string());
      const json manifest = {{"format", "adequa.hoofr_vocabulary_manifest/1"},
                             {"vocabulary", std::filesystem::path(*out).filename().string()},
                             {"words", voc.words()},
                             {"k", vo->branching},
                             {"depth", vo->depth},
                             {"seed", vo->seed},
                             {"extractor", *extractor},
                             {"augment", *augment},
                             {"images", files_j},
                             {"tool", "adequa hoofr train-vocabulary (adequa 0.1.0)"}};
      write_file_atomic(*out + ".json", dump_pretty(manifest));
      if (*as_json)
        cli::print_json(manifest);
      else
        fmt::print("{} words (k = {}, depth = {}) from {} images; wrote {} and {}.json\n", voc.words(), vo->branching, vo->depth, imgs.size(),
                   *out, *out);
    });
  }

  CLI::App* f = cli::subcommand(app, "features", "Feature extractor evaluation");
  {
    auto* c = f->add_subcommand("eval", "Repeatability, matching score and precision of HOOFR and ORB on an image pair");
    auto a = std::make_shared<std::string>(), b = std::make_shared<std::string>(), hpath = std::make_shared<std::string>();
    auto n = std::make_shared<int>(2000);
    auto as_json = std::make_shared<bool>(false);
    c->add_option("--image1", *a, "First image")->required();
    c->add_option("--image2", *b, "Second image")->required();
    c->add_option("--homography", *hpath, "3x3 homography from image1 to image2 (Oxford text format or OpenCV XML/YAML)")->required();
    c->add_option("--nfeatures", *n, "Feature budget for both extractors")->check(CLI::Range(10, 100000));
    c->add_flag("--json", *as_json, "Print the results as JSON");
    c->callback([=] {
      const cv::Mat i1 = read_image_checked(*a, cv::IMREAD_GRAYSCALE), i2 = read_image_checked(*b, cv::IMREAD_GRAYSCALE);
      if (i1.empty()) throw InputError(*a, "a file OpenCV cannot read", "an image");
      if (i2.empty()) throw InputError(*b, "a file OpenCV cannot read", "an image");
      const Eigen::Matrix3d H = hoofr::read_homography(*hpath);
      hoofr::ExtractorOptions eo;
      eo.nfeatures = *n;
      json res = {{"format", "adequa.features_eval/1"}, {"image1", *a}, {"image2", *b}, {"homography", *hpath}, {"results", json::array()}};
      std::string table = fmt::format("{:<8} {:>10} {:>14} {:>15} {:>10}\n", "", "keypoints", "repeatability", "matching score", "precision");
      for (const char* x : {"hoofr", "orb"}) {
        const auto r = hoofr::evaluate_features(x, i1, i2, H, eo, hoofr::default_pairs());
        res["results"].push_back(r.to_json());
        table += fmt::format("{:<8} {:>4}/{:<5} {:>14.3f} {:>15.3f} {:>10.3f}\n", x, r.keypoints1, r.keypoints2, r.repeatability, r.matching_score,
                             r.precision);
      }
      if (*as_json)
        cli::print_json(res);
      else
        fmt::print("{}", table);
    });
  }
}
ADEQUA_COMMANDS(hoofr_commands);
}  // namespace
