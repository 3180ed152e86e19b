// The C ABI's error plumbing: exceptions -> status codes and one-line messages.
#pragma once
#include <mutex>
#include <string>

#include "include/motus.h"

namespace motus::capi {

// Per-context last error, written by any thread; read through a thread-local copy so the
// returned pointer stays valid while other threads keep failing.
class ErrorSlot {
 public:
  void set(const std::string& message);
  void clear();
  const char* get() const;  // thread-local copy

 private:
  mutable std::mutex mu_;
  std::string message_;
};

// The failed-create slot (motus_last_error(NULL)): one per thread.
ErrorSlot& thread_create_error();

// Runs `fn` and maps what it throws to a status, recording the message in `slot`.
template <class Fn>
int guarded(ErrorSlot& slot, Fn&& fn) noexcept;

int status_from_current_exception(ErrorSlot& slot) noexcept;

template <class Fn>
int guarded(ErrorSlot& slot, Fn&& fn) noexcept {
  try {
    return fn();
  } catch (...) {
    return status_from_current_exception(slot);
  }
}

}  // namespace motus::capi
