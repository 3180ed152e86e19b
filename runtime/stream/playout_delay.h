// How far the live body trails capture: an adaptive jitter buffer over the model's windows.
//
// The delay starts at the floor the warm-up measured (scheduler_live.cpp). Each window that lands
// says what delay it needed: the time from its first committed frame's capture to its arrival,
// plus a guard. The target is the largest need over the last `memory_s` seconds, never below the
// floor nor above `cap`: one slow window (another program on the cores, a page-in) raises it at
// once, and it falls back only after a quiet stretch. The delay in use walks toward the target a
// little per published frame, so a change plays out as motion a few percent slower or faster for
// a moment rather than as a freeze or a jump.
//
// With `adaptive` off the delay is the floor for good (a delay the user chose).
#pragma once
#include <utility>

#include "runtime/stream/slot_ring.h"

namespace motus {

struct PlayoutSettings {
  double guard = 1.0 / 30;     // seconds a window should land before its first frame is due
  double memory_s = 30;        // how long a slow window keeps the target up
  double rise_per_frame = 0.002;   // seconds added per published frame (motion 6 % slower)
  double fall_per_frame = 0.0005;  // seconds taken off per published frame (1.5 % faster)
  double cap = 1.0;            // the most the delay grows to, seconds
};

class PlayoutDelay {
 public:
  explicit PlayoutDelay(const PlayoutSettings& s = {}) : s_(s) {}
  void reset(double floor, bool adaptive);
  // A window landed at `now` whose first committed frame was captured at `first_capture`.
  void on_window(double first_capture, double now);
  // The delay for the next frame to publish; call once per frame published.
  double next_frame(double now);
  double current() const { return delay_; }
  double floor() const { return floor_; }
  double target() const { return target_; }
  double max_used() const { return max_; }
  // The least slack a window has landed with (due time - arrival; negative = late), seconds.
  double min_slack() const { return min_slack_; }

 private:
  void expire(double now);
  PlayoutSettings s_;
  bool adaptive_ = false;
  double floor_ = 0, delay_ = 0, target_ = 0, max_ = 0, min_slack_ = 1e9;
  // (arrival time, needed delay), needs decreasing from front to back: the front is the target.
  SlotRing<std::pair<double, double>> needs_{64};
};

}  // namespace motus
