// The C ABI's error plumbing: exceptions -> status codes and one-line messages.
#pragma once
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <utility>

#include "include/motus.h"

namespace motus::capi {

// Per-context last error, written by any thread; read through a thread-local copy so the
// returned pointer stays valid while other threads keep failing. The feed path touches it
// without a lock: clearing a clear slot is one atomic load, and a drop is recorded as two
// counts that get() words, so a real-time audio thread neither locks nor builds a string.
class ErrorSlot {
 public:
  void set(const std::string& message);
  // motus_stream_feed_audio dropped `dropped` samples (`total` since the stream began).
  void set_dropped(uint64_t dropped, uint64_t total);
  void clear();
  const char* get() const;  // thread-local copy

 private:
  enum Kind : int { kNone, kMessage, kDropped };
  std::atomic<int> kind_{kNone};
  std::atomic<uint64_t> dropped_{0}, dropped_total_{0};
  mutable std::mutex mu_;
  std::string message_;  // guarded by mu_, with kind_ == kMessage
};

// The failed-create slot (motus_last_error(NULL)): one per thread.
ErrorSlot& thread_create_error();

// Runs `fn` and maps what it throws to a status, recording the message in `slot`. An
// ArgumentError is MOTUS_ERR_INVALID_ARGUMENT, its message naming the parameter as motus.h does,
// after `call`, the C function, when given ("motus_stream_set_style: emotion: index 7 out of
// range ..."); an InputError (a bad file) is MOTUS_ERR_BAD_INPUT.
template <class Fn>
int guarded(ErrorSlot& slot, const char* call, Fn&& fn) noexcept;
template <class Fn>
int guarded(ErrorSlot& slot, Fn&& fn) noexcept {
  return guarded(slot, nullptr, std::forward<Fn>(fn));
}

int status_from_current_exception(ErrorSlot& slot, const char* call) noexcept;

template <class Fn>
int guarded(ErrorSlot& slot, const char* call, Fn&& fn) noexcept {
  try {
    return fn();
  } catch (...) {
    return status_from_current_exception(slot, call);
  }
}

}  // namespace motus::capi
