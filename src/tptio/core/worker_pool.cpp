#include "tptio/core/worker_pool.h"

#include <algorithm>
#include <chrono>
#include <utility>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define TPTIO_CPU_RELAX() _mm_pause()
#else
#define TPTIO_CPU_RELAX() std::this_thread::yield()
#endif

namespace tptio {
namespace {

// A frame calls the pool several times within a millisecond (image bands, tracking, detection),
// and waking a sleeping thread costs ~50 us: both sides spin this long before they block (200 us
// measured no faster in `tptio bench tracking`, and spinning takes the core from OpenCV's own
// threads and, in real-time mode, from the backend).
constexpr auto kSpin = std::chrono::microseconds(50);

/// Spins until pred() or kSpin has passed; returns pred().
template <typename Pred>
bool spinFor(Pred pred) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (;;) {
    for (int i = 0; i < 64; ++i) {
      if (pred()) return true;
      TPTIO_CPU_RELAX();
    }
    if (std::chrono::steady_clock::now() >= until) return pred();
  }
}

}  // namespace

WorkerPool::WorkerPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { workerLoop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
  }
  wake_.notify_all();
  for (auto& w : workers_) w.join();
}

void WorkerPool::runChunks() {
  for (;;) {
    const int begin = next_.fetch_add(chunk_, std::memory_order_relaxed);
    if (begin >= n_) return;
    try {
      (*fn_)(begin, std::min(n_, begin + chunk_));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
      next_.store(n_, std::memory_order_relaxed);  // the other threads take no new chunk
      return;
    }
  }
}

void WorkerPool::workerLoop() {
  std::uint64_t seen = 0;
  for (;;) {
    auto fresh = [&] { return stop_.load(std::memory_order_acquire) || generation_.load(std::memory_order_acquire) != seen; };
    if (!spinFor(fresh)) {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, fresh);
    }
    if (stop_.load(std::memory_order_acquire)) return;
    seen = generation_.load(std::memory_order_acquire);
    runChunks();
    if (busy_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      std::lock_guard<std::mutex> lock(mutex_);  // the caller may be about to block
      done_.notify_one();
    }
  }
}

void WorkerPool::parallelFor(int n, int chunk, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  chunk = std::max(1, chunk);
  if (workers_.empty() || n <= chunk) {
    for (int b = 0; b < n; b += chunk) fn(b, std::min(n, b + chunk));
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = &fn;
    n_ = n;
    chunk_ = chunk;
    next_.store(0, std::memory_order_relaxed);
    error_ = nullptr;
    busy_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);  // published with the fields above
  }
  wake_.notify_all();
  runChunks();
  auto finished = [&] { return busy_.load(std::memory_order_acquire) == 0; };
  if (!spinFor(finished)) {
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, finished);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  fn_ = nullptr;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void parallelBands(WorkerPool* pool, int n, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  if (!pool || pool->threads() <= 1) {
    fn(0, n);
    return;
  }
  pool->parallelFor(n, (n + pool->threads() - 1) / pool->threads(), fn);
}

}  // namespace tptio
