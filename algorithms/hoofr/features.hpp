#pragma once
// Flat, trivially copyable feature records shared by every HOOFR block (hoofr.md §3.3): what an
// Extraction block writes on its port, what Mapping and Loop detection read. One bit packing
// everywhere (hoofr.md §2.6.2): bit k of a descriptor is bit (k mod 8) of byte k/8.
#include <array>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

namespace adequa::hoofr {

struct Keypoint {
  float x = 0, y = 0;       // level-0 pixels
  float response = 0;       // Hessian determinant R (or FAST score with the FAST ranking)
  std::uint8_t octave = 0;  // pyramid level = pattern scale index
  std::uint8_t angle_bin = 0;  // thetaIdx, 256 bins of 1.40625 degrees
  std::uint16_t reserved = 0;
};
static_assert(sizeof(Keypoint) == 16);

struct Descriptor {
  std::array<std::uint8_t, 32> bits{};
  bool bit(int k) const { return (bits[std::size_t(k >> 3)] >> (k & 7)) & 1; }
  void set_bit(int k) { bits[std::size_t(k >> 3)] |= std::uint8_t(1u << (k & 7)); }
};
static_assert(sizeof(Descriptor) == 32);

// Hamming distance (hoofr.md §2.7): XOR and popcount over four 64-bit words.
inline int hamming(const Descriptor& a, const Descriptor& b) {
  std::uint64_t wa[4], wb[4];
  std::memcpy(wa, a.bits.data(), 32);
  std::memcpy(wb, b.bits.data(), 32);
  return __builtin_popcountll(wa[0] ^ wb[0]) + __builtin_popcountll(wa[1] ^ wb[1]) +
         __builtin_popcountll(wa[2] ^ wb[2]) + __builtin_popcountll(wa[3] ^ wb[3]);
}

// The in-memory form of one image's features; keypoints[i] goes with descriptors[i].
struct FeatureSet {
  int width = 0, height = 0;
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  std::size_t size() const { return keypoints.size(); }
};

// Port layout of a FeatureSet: a 16-byte header {count, width, height, 0}, the keypoints, then
// the descriptors (48 bytes per keypoint, hoofr.md §3.3).
struct FeatureHeader {
  std::uint32_t count = 0, width = 0, height = 0, reserved = 0;
};
std::size_t feature_bytes(std::size_t count);
void pack_features(const FeatureSet& f, std::span<std::byte> out);
// InputError naming `where` when the buffer is too short for the count it declares.
FeatureSet unpack_features(std::span<const std::byte> in, const char* where);

}  // namespace adequa::hoofr
