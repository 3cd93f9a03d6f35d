#pragma once
// Offline training of the HOOFR data files: the descriptor pair table (hoofr.md §2.6.3) and the
// place-recognition vocabulary (§3.6), from a documented image list, with manifests that let
// anyone regenerate them bit for bit.
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "algorithms/hoofr/extractor.hpp"
#include "algorithms/hoofr/pair_table.hpp"
#include "algorithms/hoofr/vocabulary.hpp"
#include "harness/util/json.hpp"

namespace adequa::hoofr {

// Loads grey images (InputError naming a missing or unreadable file) and, with augment, adds
// rotations by 90, 180 and 270 degrees (exact) and by 30 and 60 degrees and a 1/1.2 scaling
// (bilinear), so that the tests are learnt over all orientations and octaves.
std::vector<cv::Mat> load_training_images(const std::vector<std::filesystem::path>& files, bool augment);

// All 1176 tests of every keypoint that Adequa's detector finds (defaults of §2.1) on the images.
TestMatrix collect_tests(const std::vector<cv::Mat>& images, const ExtractorOptions& opts);

struct PairTableResult {
  PairLearning learnt, random;  // the random table's statistics on the same keypoints
  json file;                    // the "adequa.hoofr_pairs/1" document with its manifest
};
PairTableResult learn_pair_table(const std::vector<std::filesystem::path>& files, const ExtractorOptions& opts, bool augment);

// Vocabulary from the descriptors of the images (each image one document for idf).
Vocabulary train_vocabulary(const std::vector<cv::Mat>& images, const ExtractorOptions& opts, const std::vector<int>& pairs,
                            const VocabularyOptions& vopts, const std::string& extractor = "hoofr");

}  // namespace adequa::hoofr
