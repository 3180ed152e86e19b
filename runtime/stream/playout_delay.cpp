#include "runtime/stream/playout_delay.h"

#include <algorithm>

namespace motus {

void PlayoutDelay::reset(double floor, bool adaptive) {
  adaptive_ = adaptive;
  floor_ = delay_ = target_ = max_ = floor;
  min_slack_ = 1e9;
  needs_.clear();
}

void PlayoutDelay::on_window(double first_capture, double now) {
  min_slack_ = std::min(min_slack_, first_capture + delay_ - now);
  if (!adaptive_) return;
  const double need = std::min(s_.cap, now - first_capture + s_.guard);
  // A sliding maximum: a need no larger than a later one can never be the target again.
  while (!needs_.empty() && needs_.back().second <= need) needs_.pop_back();
  needs_.push_back({now, need});
  expire(now);
}

void PlayoutDelay::expire(double now) {
  while (!needs_.empty() && needs_.front().first < now - s_.memory_s) needs_.pop_front();
  target_ = std::max(floor_, needs_.empty() ? floor_ : needs_.front().second);
}

double PlayoutDelay::next_frame(double now) {
  if (!adaptive_) return delay_;
  expire(now);
  if (delay_ < target_)
    delay_ = std::min(target_, delay_ + s_.rise_per_frame);
  else if (delay_ > target_)
    delay_ = std::max(target_, delay_ - s_.fall_per_frame);
  max_ = std::max(max_, delay_);
  return delay_;
}

}  // namespace motus
