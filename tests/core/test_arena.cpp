#include "runtime/arena.h"

#include <gtest/gtest.h>

#include <cstdint>

TEST(Arena, AlignsAndRewinds) {
  motus::Arena a(1 << 12);
  float* p = a.alloc<float>(3);
  float* q = a.alloc<float>(5);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % motus::Arena::kAlign, 0u);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(q) % motus::Arena::kAlign, 0u);
  EXPECT_NE(p, q);
  size_t m = a.mark();
  float* r = a.alloc<float>(100);
  a.rewind(m);
  EXPECT_EQ(a.alloc<float>(100), r);
  EXPECT_GE(a.peak(), a.used());
  a.reset();
  EXPECT_EQ(a.used(), 0u);
  EXPECT_EQ(a.alloc<float>(1), p);
}

TEST(Arena, RefusesToGrowPastPlan) {
  motus::Arena a(256);
  a.alloc<char>(200);
  EXPECT_THROW(a.alloc<char>(100), motus::RuntimeError);
}
