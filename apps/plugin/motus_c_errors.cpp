#include "apps/plugin/motus_c_errors.h"

#include <new>
#include <stdexcept>

#include "runtime/error.h"

namespace motus::capi {

void ErrorSlot::set(const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  message_ = message;
}

void ErrorSlot::clear() {
  std::lock_guard<std::mutex> lock(mu_);
  message_.clear();
}

const char* ErrorSlot::get() const {
  thread_local std::string copy;
  std::lock_guard<std::mutex> lock(mu_);
  copy = message_;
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
