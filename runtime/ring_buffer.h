// Lock-free single-producer single-consumer ring of trivially copyable values. Built for the
// microphone callback: push never blocks, allocates, or locks; what does not fit is dropped and
// counted, so the real-time thread never waits on the consumer.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <type_traits>

namespace motus {

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  // Capacity is rounded up to a power of two.
  explicit SpscRing(size_t min_capacity) {
    size_t cap = 1;
    while (cap < min_capacity) cap <<= 1;
    cap_ = cap;
    mask_ = cap - 1;
    // Not value-initialised: the pages stay untouched (outside the resident set) until used, so a
    // ring sized for the worst case costs memory only as far as audio actually fills it.
    data_ = std::make_unique_for_overwrite<T[]>(cap);
  }

  size_t capacity() const { return cap_; }

  // Producer side. Returns how many of the n values were stored (the rest count as dropped).
  size_t try_push(const T* src, size_t n) {
    const size_t w = write_.load(std::memory_order_relaxed);
    const size_t r = read_.load(std::memory_order_acquire);
    const size_t free_slots = cap_ - (w - r);
    const size_t k = std::min(n, free_slots);
    copy_in(w, src, k);
    write_.store(w + k, std::memory_order_release);
    if (k < n) dropped_.fetch_add(n - k, std::memory_order_relaxed);
    return k;
  }

  // Consumer side. Returns how many values were copied into dst (at most n).
  size_t try_pop(T* dst, size_t n) {
    const size_t r = read_.load(std::memory_order_relaxed);
    const size_t w = write_.load(std::memory_order_acquire);
    const size_t k = std::min(n, w - r);
    for (size_t i = 0; i < k; ++i) dst[i] = data_[(r + i) & mask_];
    read_.store(r + k, std::memory_order_release);
    return k;
  }

  // Either side: a snapshot, exact only from the consumer's point of view.
  size_t size() const { return write_.load(std::memory_order_acquire) - read_.load(std::memory_order_acquire); }
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  void copy_in(size_t w, const T* src, size_t k) {
    for (size_t i = 0; i < k; ++i) data_[(w + i) & mask_] = src[i];
  }

  size_t cap_ = 0, mask_ = 0;
  std::unique_ptr<T[]> data_;
  // Separate cache lines so producer and consumer do not false-share.
  alignas(64) std::atomic<size_t> write_{0};
  alignas(64) std::atomic<size_t> read_{0};
  alignas(64) std::atomic<uint64_t> dropped_{0};
};

}  // namespace motus
