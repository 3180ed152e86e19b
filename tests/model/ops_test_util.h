// Shared by the op tests: seeded normal data and a pool with per-worker scratch.
#pragma once
#include <cstdint>
#include <random>
#include <vector>

#include "runtime/model/ops.h"

namespace motus::test {

inline std::vector<float> randv(size_t n, uint32_t seed, float scale = 1.0f) {
  std::mt19937 g(seed);
  std::normal_distribution<float> d(0.0f, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = d(g);
  return v;
}

struct OpsCtx {
  ThreadPool pool;
  std::vector<Arena> scratch;
  ops::OpContext ctx{pool, scratch};
  explicit OpsCtx(int threads) : pool(threads), scratch(threads) {
    for (auto& a : scratch) a.reserve(64 << 20);
  }
};

}  // namespace motus::test
