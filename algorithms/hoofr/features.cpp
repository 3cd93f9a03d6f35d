#include "algorithms/hoofr/features.hpp"

#include <string>

#include "harness/util/error.hpp"

namespace adequa::hoofr {

std::size_t feature_bytes(std::size_t count) {
  return sizeof(FeatureHeader) + count * (sizeof(Keypoint) + sizeof(Descriptor));
}

void pack_features(const FeatureSet& f, std::span<std::byte> out) {
  FeatureHeader h{std::uint32_t(f.size()), std::uint32_t(f.width), std::uint32_t(f.height), 0};
  std::memcpy(out.data(), &h, sizeof h);
  std::byte* p = out.data() + sizeof h;
  if (f.size()) {
    std::memcpy(p, f.keypoints.data(), f.size() * sizeof(Keypoint));
    std::memcpy(p + f.size() * sizeof(Keypoint), f.descriptors.data(), f.size() * sizeof(Descriptor));
  }
}

FeatureSet unpack_features(std::span<const std::byte> in, const char* where) {
  FeatureSet f;
  if (in.size() < sizeof(FeatureHeader))
    throw InputError(where, std::to_string(in.size()) + " bytes", "a feature set of at least 16 bytes");
  FeatureHeader h;
  std::memcpy(&h, in.data(), sizeof h);
  if (in.size() < feature_bytes(h.count))
    throw InputError(where, std::to_string(in.size()) + " bytes for " + std::to_string(h.count) + " keypoints",
                     std::to_string(feature_bytes(h.count)) + " bytes");
  f.width = int(h.width);
  f.height = int(h.height);
  f.keypoints.resize(h.count);
  f.descriptors.resize(h.count);
  const std::byte* p = in.data() + sizeof h;
  if (h.count) {
    std::memcpy(f.keypoints.data(), p, h.count * sizeof(Keypoint));
    std::memcpy(f.descriptors.data(), p + h.count * sizeof(Keypoint), h.count * sizeof(Descriptor));
  }
  return f;
}

}  // namespace adequa::hoofr
