// WorkerPool: every index of a loop runs exactly once, on any thread count and chunk size, and
// the pool can be reused frame after frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include "tptio/core/worker_pool.h"

namespace tptio {
namespace {

TEST(WorkerPool, EveryIndexRunsExactlyOnce) {
  for (int threads : {1, 2, 4}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int n : {0, 1, 7, 8, 9, 160, 1000})
      for (int chunk : {1, 3, 8, 2000}) {
        std::vector<std::atomic<int>> hits(n);
        for (auto& h : hits) h = 0;
        pool.parallelFor(n, chunk, [&](int begin, int end) {
          ASSERT_LE(end - begin, chunk);
          for (int i = begin; i < end; ++i) ++hits[i];
        });
        for (int i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << "threads " << threads << " n " << n << " chunk " << chunk;
      }
  }
}

TEST(WorkerPool, ResultsMatchTheSequentialLoopOverManyReuses) {
  WorkerPool pool(2);
  std::vector<double> seq(300), par(300);
  for (int frame = 0; frame < 500; ++frame) {
    for (int i = 0; i < 300; ++i) seq[i] = frame * 1.5 + i * i;
    pool.parallelFor(300, 8, [&](int b, int e) {
      for (int i = b; i < e; ++i) par[i] = frame * 1.5 + i * i;
    });
    ASSERT_EQ(seq, par) << "frame " << frame;
  }
}

TEST(WorkerPool, TheWorkIsSharedBetweenThreads) {
  // Chunks that wait for each other can only finish if two threads run them at the same time.
  WorkerPool pool(2);
  std::atomic<int> arrived{0};
  std::vector<std::thread::id> who(2);
  pool.parallelFor(2, 1, [&](int b, int) {
    who[b] = std::this_thread::get_id();
    ++arrived;
    while (arrived.load() < 2) std::this_thread::yield();
  });
  EXPECT_NE(who[0], who[1]);
}

TEST(WorkerPool, BandsCoverTheRangeOncePerThread) {
  for (int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    for (int n : {1, 2, 16, 512, 513}) {
      std::vector<std::atomic<int>> hits(n);
      for (auto& h : hits) h = 0;
      std::atomic<int> calls{0};
      parallelBands(&pool, n, [&](int b, int e) {
        ++calls;
        for (int i = b; i < e; ++i) ++hits[i];
      });
      for (int i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << "threads " << threads << " n " << n;
      EXPECT_EQ(calls.load(), std::min(n, threads)) << "threads " << threads << " n " << n;
    }
  }
  int calls = 0;
  parallelBands(nullptr, 100, [&](int b, int e) {
    ++calls;
    EXPECT_EQ(b, 0);
    EXPECT_EQ(e, 100);
  });
  EXPECT_EQ(calls, 1) << "no pool: one call";
}

TEST(WorkerPool, AnExceptionReachesTheCallerAndThePoolStaysUsable) {
  for (int threads : {1, 2}) {
    WorkerPool pool(threads);
    EXPECT_THROW(pool.parallelFor(100, 4,
                                  [](int b, int e) {
                                    for (int i = b; i < e; ++i)
                                      if (i == 57) throw std::runtime_error("item 57");
                                  }),
                 std::runtime_error);
    std::atomic<int> sum{0};
    pool.parallelFor(100, 4, [&](int b, int e) { sum += e - b; });
    EXPECT_EQ(sum.load(), 100);
  }
}

}  // namespace
}  // namespace tptio
