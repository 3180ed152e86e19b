#include "runtime/thread_pool.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include "runtime/error.h"

namespace motus {

namespace {

// How long a thread spins on the pool's state before it blocks. A forward pass is on the order
// of a hundred parallel_for calls a few microseconds to a millisecond apart; waking a worker
// through the futex costs tens of microseconds each time (~6 % of a 60-frame forward on 2 cores,
// perf), so a short spin keeps both threads hot through a pass and costs at most this much CPU
// once the pass is over.
constexpr auto kSpin = std::chrono::microseconds(50);

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#endif
}

// Spins until pred() or kSpin has passed; returns pred().
template <class Pred>
bool spin_until(Pred pred) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (int i = 0;; ++i) {
    if (pred()) return true;
    cpu_relax();
    if ((i & 63) == 63 && std::chrono::steady_clock::now() >= until) return pred();
  }
}

}  // namespace

ThreadPool::ThreadPool(int threads) : threads_(threads) {
  if (threads < 1 || threads > 1024)
    throw ArgumentError("thread pool", ": thread count must be 1..1024, got " + std::to_string(threads));
  workers_.reserve(threads - 1);
  for (int w = 1; w < threads; ++w) workers_.emplace_back([this, w] { worker_main(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_.store(true);
  }
  start_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

int ThreadPool::hardware_threads() {
  unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

void ThreadPool::run_range(int worker) {
  // Even split; the first (n % threads) workers take one extra item.
  const int base = n_ / threads_, extra = n_ % threads_;
  const int begin = worker * base + std::min(worker, extra);
  const int end = begin + base + (worker < extra ? 1 : 0);
  if (begin >= end) return;
  try {
    call_(fn_, begin, end, worker);
  } catch (...) {
    std::lock_guard<std::mutex> lock(mu_);
    if (!error_) error_ = std::current_exception();
  }
}

void ThreadPool::worker_main(int worker) {
  uint64_t seen = 0;
  for (;;) {
    auto ready = [&] { return stop_.load(std::memory_order_acquire) || generation_.load(std::memory_order_acquire) != seen; };
    if (!spin_until(ready)) {
      std::unique_lock<std::mutex> lock(mu_);
      start_cv_.wait(lock, ready);
    }
    if (stop_.load(std::memory_order_acquire)) return;
    seen = generation_.load(std::memory_order_acquire);
    run_range(worker);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      // The caller may be blocked (it spun past kSpin): wake it under the lock it waits with.
      std::lock_guard<std::mutex> lock(mu_);
      done_cv_.notify_one();
    }
  }
}

void ThreadPool::run(int n, Trampoline call, void* fn) {
  if (n <= 0) return;
  if (threads_ == 1 || n == 1) {
    call(fn, 0, n, 0);
    return;
  }
  {
    // Under the lock: a worker between its predicate check and its wait cannot miss the bump.
    std::lock_guard<std::mutex> lock(mu_);
    call_ = call;
    fn_ = fn;
    n_ = n;
    error_ = nullptr;
    pending_.store(threads_ - 1, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
  }
  start_cv_.notify_all();
  run_range(0);
  auto done = [&] { return pending_.load(std::memory_order_acquire) == 0; };
  std::exception_ptr err;
  if (!spin_until(done)) {
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, done);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = nullptr;
    err = error_;
    error_ = nullptr;
  }
  if (err) std::rethrow_exception(err);
}

}  // namespace motus
