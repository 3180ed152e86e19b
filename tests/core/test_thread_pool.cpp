#include "runtime/thread_pool.h"
#include "runtime/error.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <numeric>
#include <set>
#include <stdexcept>
#include <vector>

using motus::ThreadPool;

TEST(ThreadPool, CoversEveryIndexExactlyOnce) {
  for (int threads : {1, 2, 3, 7}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.size(), threads);
    for (int n : {0, 1, 2, 5, 100, 1001}) {
      std::vector<int> hits(n, 0);
      std::vector<int> by_worker(n, -1);
      pool.parallel_for(n, [&](int b, int e, int w) {
        ASSERT_LT(w, threads);
        for (int i = b; i < e; ++i) {
          hits[i]++;
          by_worker[i] = w;
        }
      });
      for (int i = 0; i < n; ++i) EXPECT_EQ(hits[i], 1) << "n=" << n << " i=" << i;
      // Ranges are contiguous and in worker order.
      for (int i = 1; i < n; ++i) EXPECT_LE(by_worker[i - 1], by_worker[i]);
    }
  }
}

TEST(ThreadPool, UsesSeveralWorkersAndReusesThem) {
  ThreadPool pool(3);
  std::set<int> seen;
  std::mutex mu;
  for (int rep = 0; rep < 200; ++rep)
    pool.parallel_for(3, [&](int, int, int w) {
      std::lock_guard<std::mutex> l(mu);
      seen.insert(w);
    });
  EXPECT_EQ(seen, (std::set<int>{0, 1, 2}));
}

TEST(ThreadPool, RethrowsWorkerException) {
  ThreadPool pool(2);
  EXPECT_THROW(pool.parallel_for(10,
                                 [](int b, int, int) {
                                   if (b > 0) throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  // Still usable afterwards.
  std::atomic<int> sum{0};
  pool.parallel_for(10, [&](int b, int e, int) { sum += e - b; });
  EXPECT_EQ(sum.load(), 10);
}

TEST(ThreadPool, RejectsBadCount) {
  EXPECT_THROW({ ThreadPool p(0); }, motus::ArgumentError);
  EXPECT_THROW({ ThreadPool p(-3); }, motus::ArgumentError);
}
