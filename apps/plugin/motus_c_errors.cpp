#include "apps/plugin/motus_c_errors.h"

#include <new>
#include <stdexcept>

#include "runtime/error.h"

namespace motus::capi {

void ErrorSlot::set(const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  message_ = message;
  kind_.store(kMessage, std::memory_order_release);
}

void ErrorSlot::set_dropped(uint64_t dropped, uint64_t total) {
  dropped_.store(dropped, std::memory_order_relaxed);
  dropped_total_.store(total, std::memory_order_relaxed);
  kind_.store(kDropped, std::memory_order_release);
}

void ErrorSlot::clear() {
  int kind = kind_.load(std::memory_order_acquire);
  if (kind == kNone) return;
  // A drop left no string behind: the feed after it clears without a lock too.
  if (kind == kDropped && kind_.compare_exchange_strong(kind, kNone, std::memory_order_acq_rel)) return;
  std::lock_guard<std::mutex> lock(mu_);
  message_.clear();
  kind_.store(kNone, std::memory_order_release);
}

const char* ErrorSlot::get() const {
  thread_local std::string copy;
  switch (kind_.load(std::memory_order_acquire)) {
    case kDropped:
      copy = "motus_stream_feed_audio: the live input queue (" + std::to_string(MOTUS_LIVE_INPUT_SECONDS) +
             " s of audio) is full: " + std::to_string(dropped_.load(std::memory_order_relaxed)) + " samples dropped, " +
             std::to_string(dropped_total_.load(std::memory_order_relaxed)) +
             " in all; feed in real time, or use MOTUS_MODE_OFFLINE for files";
      break;
    case kMessage: {
      std::lock_guard<std::mutex> lock(mu_);
      copy = message_;
      break;
    }
    default:
      copy.clear();
  }
  return copy.c_str();
}

ErrorSlot& thread_create_error() {
  thread_local ErrorSlot slot;
  return slot;
}

namespace {

// The runtime's parameter names, as motus.h spells them where they differ.
std::string c_name(const std::string& param) {
  if (param == "smoothing") return "cutoff_hz";
  return param;
}

}  // namespace

int status_from_current_exception(ErrorSlot& slot, const char* call) noexcept {
  // Recording the message may itself throw bad_alloc: then only the status survives.
  try {
    throw;
  } catch (const ArgumentError& e) {
    try { slot.set((call ? std::string(call) + ": " : std::string()) + e.message(c_name(e.param))); } catch (...) {}
    return MOTUS_ERR_INVALID_ARGUMENT;
  } catch (const InputError& e) {
    try { slot.set(e.what()); } catch (...) {}
    return MOTUS_ERR_BAD_INPUT;
  } catch (const std::invalid_argument& e) {
    try { slot.set(e.what()); } catch (...) {}
    return MOTUS_ERR_INVALID_ARGUMENT;
  } catch (const std::bad_alloc&) {
    try { slot.set("out of memory"); } catch (...) {}
    return MOTUS_ERR_OUT_OF_MEMORY;
  } catch (const RuntimeError& e) {
    try { slot.set(e.what()); } catch (...) {}
    return MOTUS_ERR_RUNTIME;
  } catch (const std::exception& e) {
    try { slot.set(std::string("internal error: ") + e.what()); } catch (...) {}
    return MOTUS_ERR_INTERNAL;
  } catch (...) {
    try { slot.set("internal error: unknown exception"); } catch (...) {}
    return MOTUS_ERR_INTERNAL;
  }
}

}  // namespace motus::capi
