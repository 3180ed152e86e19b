// A fixed set of worker threads that the model kernels split their work over. The caller's
// thread takes part as worker 0, so ThreadPool(1) runs everything inline and ThreadPool(n)
// starts n-1 threads once, at construction; nothing is spawned per call.
//
// parallel_for(n, fn) cuts [0, n) into size() contiguous ranges, one per worker, and calls
// fn(begin, end, worker) for each non-empty range. Kernels that want results that do not depend
// on the thread count make `n` a count of fixed-size tiles (never a function of size()).
#pragma once
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <type_traits>
#include <atomic>
#include <vector>

namespace motus {

class ThreadPool {
 public:
  using RangeFn = std::function<void(int begin, int end, int worker)>;

  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return threads_; }

  // Blocks until every range is done. Not re-entrant: fn must not call parallel_for on the
  // same pool. An exception thrown by fn is rethrown here (the first one, after all finish).
  // Any callable (void(int begin, int end, int worker)) is taken by reference, never copied
  // into a std::function, so a call does not allocate.
  template <class F>
  void parallel_for(int n, F&& fn) {
    using Fn = std::remove_reference_t<F>;
    run(n, [](void* f, int b, int e, int w) { (*static_cast<Fn*>(f))(b, e, w); },
        const_cast<void*>(static_cast<const void*>(&fn)));
  }

  // Number of threads the machine offers (at least 1), for defaults chosen by the caller.
  static int hardware_threads();

 private:
  using Trampoline = void (*)(void* fn, int begin, int end, int worker);
  void run(int n, Trampoline call, void* fn);
  void worker_main(int worker);
  void run_range(int worker);

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  std::atomic<uint64_t> generation_{0};  // bumped once per parallel_for; workers wait for a new value
  std::atomic<int> pending_{0};          // workers that have not yet finished the current generation
  std::atomic<bool> stop_{false};
  Trampoline call_ = nullptr;
  void* fn_ = nullptr;
  int n_ = 0;
  std::exception_ptr error_;
};

}  // namespace motus
