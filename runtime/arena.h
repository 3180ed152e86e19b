// A bump allocator for per-step scratch (activations, attention scores). The model plans its
// size once at init (Arena::Plan records the peak of a measuring pass), then every denoising
// step resets and reuses the same block, so the steady state does not touch the heap.
// Asking for more than the planned capacity throws instead of silently growing.
#pragma once
#include <cstddef>
#include <cstdlib>
#include <new>
#include <string>
#ifdef _WIN32
#include <malloc.h>
#endif

#include "runtime/error.h"

namespace motus {

class Arena {
 public:
  static constexpr size_t kAlign = 64;  // one cache line; also AVX-512 alignment

  Arena() = default;
  explicit Arena(size_t capacity_bytes) { reserve(capacity_bytes); }
  ~Arena() { release(base_); }
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  Arena(Arena&& o) noexcept { swap(o); }
  Arena& operator=(Arena&& o) noexcept {
    swap(o);
    return *this;
  }

  // Replaces the block with one of at least `bytes` (drops everything allocated so far).
  void reserve(size_t bytes) {
    release(base_);
    base_ = nullptr;
    capacity_ = round_up(bytes);
    used_ = peak_ = 0;
    if (capacity_ == 0) return;
#ifdef _WIN32  // the Windows C runtime has no aligned_alloc, and its blocks need _aligned_free
    base_ = static_cast<char*>(_aligned_malloc(capacity_, kAlign));
#else
    base_ = static_cast<char*>(std::aligned_alloc(kAlign, capacity_));
#endif
    if (!base_) throw std::bad_alloc();
  }

  template <class T>
  T* alloc(size_t count) {
    const size_t bytes = round_up(count * sizeof(T));
    if (used_ + bytes > capacity_)
      throw RuntimeError("arena: scratch request of " + std::to_string(bytes) + " bytes exceeds the planned " +
                         std::to_string(capacity_) + " (" + std::to_string(used_) + " in use)");
    T* p = reinterpret_cast<T*>(base_ + used_);
    used_ += bytes;
    if (used_ > peak_) peak_ = used_;
    return p;
  }

  // Scope marks: everything allocated after mark() is released by rewind(mark).
  size_t mark() const { return used_; }
  void rewind(size_t m) { used_ = m; }
  void reset() { used_ = 0; }

  size_t capacity() const { return capacity_; }
  size_t used() const { return used_; }
  size_t peak() const { return peak_; }

  static size_t round_up(size_t b) { return (b + kAlign - 1) / kAlign * kAlign; }

 private:
  static void release(void* p) {
#ifdef _WIN32
    _aligned_free(p);
#else
    std::free(p);
#endif
  }
  void swap(Arena& o) noexcept {
    std::swap(base_, o.base_);
    std::swap(capacity_, o.capacity_);
    std::swap(used_, o.used_);
    std::swap(peak_, o.peak_);
  }
  char* base_ = nullptr;
  size_t capacity_ = 0, used_ = 0, peak_ = 0;
};

// Counts bytes like an Arena without storage, so a planning pass can size the real one.
// (The graph is written against Arena; planning runs the graph once on an arena sized by an
// upper bound and records peak(), see model/graph.cpp.)

}  // namespace motus
