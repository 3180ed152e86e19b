// A double-ended queue for the live tick whose slots keep their storage: a std::deque frees
// and allocates a block every few dozen pushes, and a Pose copied into a fresh deque element
// allocates its rotations every time. Here push_back assigns into a slot that has held a value
// before (a Pose's vector keeps its capacity), so once the queue has reached its working size
// a push or a pop allocates nothing. It grows (doubling, moving its values) only when full.
// Single-threaded.
#pragma once
#include <cstddef>
#include <utility>
#include <vector>

namespace motus {

template <typename T>
class SlotRing {
 public:
  explicit SlotRing(size_t capacity = 16) : slots_(round_up(capacity)) {}

  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  size_t capacity() const { return slots_.size(); }

  T& operator[](size_t i) { return slots_[(head_ + i) & (slots_.size() - 1)]; }
  const T& operator[](size_t i) const { return slots_[(head_ + i) & (slots_.size() - 1)]; }
  T& front() { return (*this)[0]; }
  const T& front() const { return (*this)[0]; }
  T& back() { return (*this)[size_ - 1]; }
  const T& back() const { return (*this)[size_ - 1]; }

  void push_back(const T& v) { next_slot() = v; }
  // The slot the next value goes into, already counted in size(): fill it in place.
  T& next_slot() {
    if (size_ == slots_.size()) grow();
    ++size_;
    return back();
  }
  void pop_front() {
    head_ = (head_ + 1) & (slots_.size() - 1);
    --size_;
  }
  void pop_back() { --size_; }
  // Every free slot gets a copy of `v`: storage sized up front, so that even the first pushes
  // into a slot allocate nothing.
  void fill_free_slots(const T& v) {
    for (size_t i = size_; i < slots_.size(); ++i) (*this)[i] = v;
  }
  // Keeps the first n values (n <= size()).
  void truncate(size_t n) { size_ = n; }
  void clear() { size_ = 0; }

 private:
  static size_t round_up(size_t n) {
    size_t c = 1;
    while (c < n && c < (size_t{1} << 40)) c <<= 1;
    return c;
  }
  void grow() {
    std::vector<T> bigger(slots_.size() * 2);
    for (size_t i = 0; i < size_; ++i) bigger[i] = std::move((*this)[i]);
    // The free slots' storage comes along too, for the pushes to come.
    for (size_t i = size_; i < slots_.size(); ++i) bigger[i] = std::move((*this)[i]);
    slots_ = std::move(bigger);
    head_ = 0;
  }

  std::vector<T> slots_;
  size_t head_ = 0, size_ = 0;
};

}  // namespace motus
