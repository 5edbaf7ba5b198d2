#pragma once
// A small fixed pool of worker threads for data-parallel loops inside one frame (the frontend's
// per-feature tracking, image bands). Between loops the workers spin for 50 us before they sleep
// (a frame makes several calls within a millisecond; a wake-up costs ~50 us). The caller's thread takes part, so WorkerPool(1) runs everything inline
// and WorkerPool(2) starts one worker. Loops over independent items that write only their own
// slots give the same result whatever the thread count: replay stays deterministic.
//
// Own threads instead of cv::parallel_for_: OpenCV's thread count is process-wide
// (cv::setNumThreads), and ThermalPoint's inference sets it; the frontend's count is its own
// configuration.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tptio {

class WorkerPool {
 public:
  /// threads: threads that run a loop, the caller's included (<= 1: inline, no thread started).
  explicit WorkerPool(int threads = 1);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Calls fn(begin, end) on consecutive chunks of [0, n) of at most `chunk` items, from the
  /// caller's thread and the workers, and returns when all are done. Chunks are handed out
  /// dynamically (items may differ in cost). An exception thrown by fn is rethrown here after
  /// every thread has stopped (the first one; the chunks not yet started are skipped). fn must
  /// not call parallelFor of the same pool.
  void parallelFor(int n, int chunk, const std::function<void(int begin, int end)>& fn);

 private:
  void workerLoop();
  void runChunks();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::atomic<std::uint64_t> generation_{0};  ///< incremented per loop; workers wait for a new one
  std::atomic<int> busy_{0};                  ///< workers still in the current loop
  std::atomic<bool> stop_{false};
  // The current loop.
  const std::function<void(int, int)>* fn_ = nullptr;
  int n_ = 0, chunk_ = 1;
  std::atomic<int> next_{0};
  std::exception_ptr error_;  ///< the loop's first exception (guarded by mutex_)
};

/// fn(begin, end) once per thread of `pool` on contiguous bands of [0, n) (image rows: a band
/// stays with one thread); a single call fn(0, n) without a pool or with one thread.
void parallelBands(WorkerPool* pool, int n, const std::function<void(int begin, int end)>& fn);

}  // namespace tptio
