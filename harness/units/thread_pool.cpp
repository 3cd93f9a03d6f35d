#include "harness/units/thread_pool.hpp"

#include <algorithm>

namespace adequa {

ThreadPool::ThreadPool(int threads) {
  for (int i = 1; i < std::max(1, threads); ++i) workers_.emplace_back([this, i] { worker(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
}

static void chunk_range(std::size_t n, int parts, int k, std::size_t& b, std::size_t& e) {
  std::size_t base = n / parts, rem = n % parts;
  b = k * base + std::min<std::size_t>(k, rem);
  e = b + base + (std::size_t(k) < rem ? 1 : 0);
}

void ThreadPool::worker(int index) {
  std::uint64_t seen = 0;
  for (;;) {
    const std::function<void(std::size_t, std::size_t, int)>* job;
    std::size_t n;
    {
      std::unique_lock lk(mu_);
      cv_.wait(lk, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      job = job_;
      n = n_;
    }
    std::size_t b, e;
    chunk_range(n, size(), index, b, e);
    try {
      if (b < e) (*job)(b, e, index);
    } catch (...) {
      std::lock_guard lk(mu_);
      if (!error_) error_ = std::current_exception();
    }
    {
      std::lock_guard lk(mu_);
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::parallel_for(std::size_t n, const std::function<void(std::size_t, std::size_t, int)>& fn) {
  if (workers_.empty() || n <= 1) {
    if (n) fn(0, n, 0);
    return;
  }
  {
    std::lock_guard lk(mu_);
    job_ = &fn;
    n_ = n;
    pending_ = int(workers_.size());
    error_ = nullptr;
    ++generation_;
  }
  cv_.notify_all();
  std::size_t b, e;
  chunk_range(n, size(), 0, b, e);
  std::exception_ptr mine;
  try {
    if (b < e) fn(b, e, 0);
  } catch (...) {
    mine = std::current_exception();
  }
  std::unique_lock lk(mu_);
  done_cv_.wait(lk, [&] { return pending_ == 0; });
  job_ = nullptr;
  if (mine) std::rethrow_exception(mine);
  if (error_) std::rethrow_exception(error_);
}

}  // namespace adequa
