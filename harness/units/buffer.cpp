#include "harness/units/buffer.hpp"

namespace adequa {

void HostMemory::allocate(Buffer& b, std::size_t bytes) {
  b.space = name_;
  b.bytes = bytes;
  if (b.host.size() < bytes) b.host.resize(bytes);
}

void HostMemory::copy_to_host(const Buffer& src, Buffer& dst) {
  allocate(dst, src.bytes);
  if (src.bytes) std::memcpy(dst.host.data(), src.host.data(), src.bytes);
}

void HostMemory::copy_from_host(const Buffer& src, Buffer& dst) { copy_to_host(src, dst); }

}  // namespace adequa
