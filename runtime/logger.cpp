#include "runtime/logger.h"

#include <atomic>

#include <spdlog/spdlog.h>

namespace motus {
namespace {

std::shared_ptr<spdlog::logger>& installed() {
  static std::shared_ptr<spdlog::logger> l;
  return l;
}
std::atomic<spdlog::logger*> current{nullptr};

}  // namespace

spdlog::logger& logger() {
  spdlog::logger* l = current.load(std::memory_order_acquire);
  return l ? *l : *spdlog::default_logger_raw();
}

void set_logger(std::shared_ptr<spdlog::logger> l) {
  current.store(l.get(), std::memory_order_release);
  installed() = std::move(l);
}

}  // namespace motus
