// The C ABI's error plumbing: exceptions -> status codes and one-line messages.
#pragma once
#include <mutex>
#include <string>
#include <utility>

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
