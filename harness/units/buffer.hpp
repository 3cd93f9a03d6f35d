#pragma once
// Buffers and memory spaces. Every value on an edge is a flat array of bytes living in one memory
// space; blocks view it as a span of a trivially copyable type. A memory space knows how to
// allocate its buffers and copy them to and from host memory; the host space is plain memory.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace adequa {

struct Buffer {
  std::string space = "host";   // memory space the data lives in
  std::size_t bytes = 0;        // valid bytes this frame (may differ from the declared size)
  std::vector<std::byte> host;  // storage when the space is host memory
  std::shared_ptr<void> device; // opaque device allocation (e.g. a cl_mem wrapper) otherwise
  std::size_t device_capacity = 0;

  template <class T>
  std::span<const T> view() const {
    static_assert(std::is_trivially_copyable_v<T>);
    return {reinterpret_cast<const T*>(host.data()), bytes / sizeof(T)};
  }
  template <class T>
  std::span<T> view_mut() {
    static_assert(std::is_trivially_copyable_v<T>);
    return {reinterpret_cast<T*>(host.data()), bytes / sizeof(T)};
  }
  // Copies a value or array into host storage (host buffers only).
  template <class T>
  void assign(std::span<const T> data) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes = data.size_bytes();
    if (host.size() < bytes) host.resize(bytes);
    if (bytes) std::memcpy(host.data(), data.data(), bytes);
  }
};

class MemorySpace {
 public:
  virtual ~MemorySpace() = default;
  virtual const std::string& name() const = 0;
  virtual bool is_host() const = 0;
  // Makes b a buffer of this space able to hold `bytes`, keeping its storage when large enough.
  virtual void allocate(Buffer& b, std::size_t bytes) = 0;
  // Copies src (in this space) into dst (host memory), and host memory into this space.
  virtual void copy_to_host(const Buffer& src, Buffer& dst) = 0;
  virtual void copy_from_host(const Buffer& src, Buffer& dst) = 0;
};

class HostMemory final : public MemorySpace {
 public:
  explicit HostMemory(std::string name = "host") : name_(std::move(name)) {}
  const std::string& name() const override { return name_; }
  bool is_host() const override { return true; }
  void allocate(Buffer& b, std::size_t bytes) override;
  void copy_to_host(const Buffer& src, Buffer& dst) override;
  void copy_from_host(const Buffer& src, Buffer& dst) override;

 private:
  std::string name_;
};

}  // namespace adequa
