// One monotonic clock for every stage (audio capture, scheduler, renderer, VMC sender), so
// timestamps taken in different threads compare directly. Seconds since a process-wide epoch
// fixed at the first call; never jumps with wall-clock changes.
#pragma once
#include <chrono>

namespace motus {

using Clock = std::chrono::steady_clock;

// Seconds on the motus clock. The epoch is the first call in the process.
double now_seconds();

// Blocks until now_seconds() >= t (returns at once if t is in the past).
void sleep_until_seconds(double t);

// Converts between the motus clock and steady_clock time points.
Clock::time_point to_time_point(double seconds);
double to_seconds(Clock::time_point tp);

// The calling thread's CPU time in seconds (not the motus clock): what a piece of work costs on
// one core, which on a shared machine wall time would overstate.
double thread_cpu_seconds();

}  // namespace motus
