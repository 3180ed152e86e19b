// motus_log_set: the runtime logs through motus::logger() (runtime/logger.h); the C boundary
// installs a logger of its own there, with one sink that hands each line to the host's callback,
// or to stderr when there is none. spdlog's default logger stays the host's. The logger is
// installed once, before any library thread exists (on the first load, create or
// motus_log_set); after that only the callback and the level change, under the sink's lock.
#include <cstdio>
#include <mutex>
#include <string>

#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>

#include "apps/plugin/motus_c_log.h"
#include "runtime/logger.h"

namespace motus::capi {
namespace {

int to_motus_level(spdlog::level::level_enum l) {
  switch (l) {
    case spdlog::level::trace:
    case spdlog::level::debug: return MOTUS_LOG_DEBUG;
    case spdlog::level::info: return MOTUS_LOG_INFO;
    case spdlog::level::warn: return MOTUS_LOG_WARN;
    default: return MOTUS_LOG_ERROR;
  }
}

spdlog::level::level_enum to_spdlog_level(int l) {
  switch (l) {
    case MOTUS_LOG_DEBUG: return spdlog::level::debug;
    case MOTUS_LOG_INFO: return spdlog::level::info;
    case MOTUS_LOG_WARN: return spdlog::level::warn;
    case MOTUS_LOG_ERROR: return spdlog::level::err;
    default: return spdlog::level::off;
  }
}

class HostSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  void set(motus_log_fn fn, void* user) {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = fn;
    user_ = user;
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const std::string text(msg.payload.data(), msg.payload.size());
    if (fn_) {
      try {
        fn_(to_motus_level(msg.level), text.c_str(), user_);
      } catch (...) {  // a C++ host's callback that throws must not unwind through the library
      }
      return;
    }
    std::fprintf(stderr, "motus: %s: %s\n", spdlog::level::to_string_view(msg.level).data(), text.c_str());
  }
  void flush_() override { std::fflush(stderr); }

 private:
  motus_log_fn fn_ = nullptr;
  void* user_ = nullptr;
};

HostSink& sink() {
  static auto s = std::make_shared<HostSink>();
  static const bool installed = [] {
    auto logger = std::make_shared<spdlog::logger>("motus", s);
    logger->set_level(spdlog::level::info);
    motus::set_logger(logger);
    return true;
  }();
  (void)installed;
  return *s;
}

}  // namespace

void install_log_sink() { sink(); }

int set_log(motus_log_fn fn, void* user, int min_level) {
  if (min_level < MOTUS_LOG_DEBUG || min_level > MOTUS_LOG_OFF) return MOTUS_ERR_INVALID_ARGUMENT;
  sink().set(fn, user);
  motus::logger().set_level(to_spdlog_level(min_level));
  return MOTUS_OK;
}

}  // namespace motus::capi
