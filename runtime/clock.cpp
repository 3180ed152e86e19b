#include "runtime/clock.h"

#include <time.h>

#include <thread>

namespace motus {
namespace {
Clock::time_point epoch() {
  // A function-local static: initialised once, thread-safe, the same for every caller.
  static const Clock::time_point e = Clock::now();
  return e;
}
}  // namespace

double to_seconds(Clock::time_point tp) { return std::chrono::duration<double>(tp - epoch()).count(); }

Clock::time_point to_time_point(double seconds) {
  return epoch() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

double now_seconds() { return to_seconds(Clock::now()); }

void sleep_until_seconds(double t) { std::this_thread::sleep_until(to_time_point(t)); }

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace motus
