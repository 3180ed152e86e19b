// The live playout delay as a pure function of when windows land: it starts at the floor, rises
// toward what a late window needed by a bounded step per frame, stays up while slow windows are
// remembered, eases back to the floor after a quiet stretch, and stays put when fixed.
#include <gtest/gtest.h>

#include "runtime/stream/playout_delay.h"

namespace motus {
namespace {

constexpr double kTick = 1.0 / 30;

PlayoutSettings settings() {
  PlayoutSettings s;
  s.guard = 0.030;
  s.memory_s = 5;
  s.rise_per_frame = 0.002;
  s.fall_per_frame = 0.001;
  s.cap = 0.8;
  return s;
}

// Publishes frames for `seconds` from `t`, returning the delay after the last one.
double play(PlayoutDelay& d, double& t, double seconds) {
  double delay = d.current();
  for (const double end = t + seconds; t < end; t += kTick) delay = d.next_frame(t);
  return delay;
}

// `n` windows, one every two frames, each needing `need` (capture to arrival).
void windows_needing(PlayoutDelay& d, double& t, double need, int n) {
  for (int i = 0; i < n; ++i) {
    d.on_window(t - need, t);
    play(d, t, 2 * kTick);
  }
}

TEST(PlayoutDelay, WindowsWithinTheFloorLeaveItAlone) {
  PlayoutDelay d(settings());
  d.reset(0.25, true);
  double t = 10;
  windows_needing(d, t, 0.15, 100);  // needed 0.15 + guard < 0.25
  EXPECT_DOUBLE_EQ(d.current(), 0.25);
  EXPECT_DOUBLE_EQ(d.max_used(), 0.25);
  EXPECT_NEAR(d.min_slack(), 0.10, 1e-9);
}

TEST(PlayoutDelay, ALateWindowRaisesItGraduallyAndItEasesBackAfterTheMemory) {
  const PlayoutSettings s = settings();
  PlayoutDelay d(s);
  d.reset(0.25, true);
  double t = 10;
  d.on_window(t - 0.32, t);  // landed 70 ms after its first frame was due
  EXPECT_NEAR(d.min_slack(), -0.07, 1e-9);
  EXPECT_NEAR(d.target(), 0.32 + s.guard, 1e-9);
  // One frame moves it by at most the rise step: no jump in the motion.
  const double first = d.next_frame(t);
  EXPECT_NEAR(first, 0.25 + s.rise_per_frame, 1e-12);
  t += kTick;
  // Within the memory it reaches the need and holds there.
  EXPECT_NEAR(play(d, t, 3.0), 0.35, 1e-9);
  EXPECT_NEAR(d.max_used(), 0.35, 1e-9);
  // A quiet stretch longer than the memory: back down to the floor, never below it.
  windows_needing(d, t, 0.1, 300);
  EXPECT_DOUBLE_EQ(d.current(), 0.25);
  EXPECT_NEAR(d.max_used(), 0.35, 1e-9);
}

TEST(PlayoutDelay, TheLargerOfTwoRecentNeedsWinsAndTheCapHolds) {
  const PlayoutSettings s = settings();
  PlayoutDelay d(s);
  d.reset(0.25, true);
  double t = 10;
  d.on_window(t - 0.40, t);
  play(d, t, 1.0);
  d.on_window(t - 0.30, t);  // a smaller need later does not lower the target
  EXPECT_NEAR(d.target(), 0.40 + s.guard, 1e-9);
  play(d, t, s.memory_s - 1.5);
  EXPECT_NEAR(d.target(), 0.40 + s.guard, 1e-9);
  play(d, t, 1.0);  // the 0.40 need has expired, the 0.30 one has not
  EXPECT_NEAR(d.target(), 0.30 + s.guard, 1e-9);
  d.on_window(t - 5.0, t);  // a stall of seconds: the delay grows to the cap, no further
  EXPECT_DOUBLE_EQ(d.target(), s.cap);
  play(d, t, 10 * s.cap);
  EXPECT_LE(d.max_used(), s.cap);
}

TEST(PlayoutDelay, AFixedDelayNeverMoves) {
  PlayoutDelay d(settings());
  d.reset(0.6, false);
  double t = 10;
  d.on_window(t - 1.0, t);
  EXPECT_NEAR(d.min_slack(), -0.4, 1e-9);
  EXPECT_DOUBLE_EQ(play(d, t, 5.0), 0.6);
  EXPECT_DOUBLE_EQ(d.max_used(), 0.6);
}

}  // namespace
}  // namespace motus
