#pragma once
// A fixed pool of worker threads for data-parallel block implementations (the cpu_pool unit).
// parallel_for splits [0, n) into contiguous chunks, one per thread, the caller taking the first.
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace adequa {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return int(workers_.size()) + 1; }
  // fn(begin, end, chunk_index) over chunks of [0, n); returns when all chunks are done.
  // The chunking depends only on n and size(), so results that depend on chunk order are
  // reproducible. Exceptions from a chunk are rethrown on the caller.
  void parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t, int)>& fn);

 private:
  void worker(int index);
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  const std::function<void(std::size_t, std::size_t, int)>* job_ = nullptr;
  std::size_t n_ = 0;
  std::uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace adequa
