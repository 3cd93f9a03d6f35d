// Registers HOOFR-SLAM as algorithm "hoofr": stereo SLAM on any KITTI-layout folder (rendered or
// real), with the HOOFR extractor or, with --extractor orb, OpenCV's ORB at the same budget.
#include "algorithms/hoofr/slam.hpp"
#include "harness/data/dataset.hpp"
#include "harness/exec/algorithm.hpp"
#include "harness/util/error.hpp"

namespace {
const bool registered = [] {
  adequa::AlgorithmRegistry::instance().add(
      {"hoofr", "HOOFR-SLAM: Extraction (HOOFR or ORB), Mapping, Loop detection, Map processing; KITTI-layout stereo",
       [](const adequa::AlgorithmOptions& o) -> std::unique_ptr<adequa::Algorithm> {
         if (o.dataset.empty() && !o.graph_only) throw adequa::InputError("--algorithm hoofr", "no --dataset", "--dataset DIR, a KITTI-layout folder");
         adequa::json extra = o.extra;
         if (!o.preset.empty()) {
           // A preset is a JSON file of the same keys as --set (HoofrOptions::from_json).
           adequa::json p = adequa::load_json_file(o.preset);
           if (!p.is_object()) throw adequa::InputError(o.preset, adequa::describe(p), "a JSON object of hoofr options");
           for (auto& [k, v] : p.items())
             if (!extra.contains(k)) extra[k] = v;
         }
         std::shared_ptr<const adequa::Dataset> ds;
         if (!o.dataset.empty()) ds = adequa::open_dataset(o.dataset);
         return std::make_unique<adequa::hoofr::HoofrSlam>(adequa::hoofr::HoofrOptions::from_json(extra), ds);
       }});
  return true;
}();
}  // namespace
