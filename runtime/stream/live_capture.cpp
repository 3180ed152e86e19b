#include "runtime/stream/live_capture.h"

#include <algorithm>
#include <string>

#include "runtime/clock.h"
#include "runtime/error.h"
#include "runtime/stream/features.h"

namespace motus {

LiveCapture::LiveCapture(size_t ring_seconds)
    : ring_(ring_seconds * kAudioRate),
      anchors_ring_(4096),
      raw_ring_(ring_seconds * 48000),
      raw_chunks_(4096) {
  scratch_.resize(4096);
  raw_scratch_.resize(4096);
  resampled_.reserve(4 * 4096 + 1024);  // 4096 raw samples at >= 4 kHz, and the filter's tail
}

size_t LiveCapture::push(const float* samples, size_t n, double capture_time, int sample_rate) {
  if (sample_rate != kAudioRate && (sample_rate < Resampler::kMinRate || sample_rate > Resampler::kMaxRate))
    throw InputError("audio", "sample rate " + std::to_string(sample_rate) + " Hz is outside " +
                                  std::to_string(static_cast<int>(Resampler::kMinRate)) + ".." +
                                  std::to_string(static_cast<int>(Resampler::kMaxRate)));
  if (input_done_.load(std::memory_order_relaxed) || n == 0) return n;
  if (sample_rate != kAudioRate) raw_mode_ = true;
  if (raw_mode_) {
    // Samples first, then the record that tells the tick thread they are there; a push that
    // finds no room for its record keeps nothing (the record ring holds 4096 pushes).
    if (raw_chunks_.size() >= raw_chunks_.capacity()) {
      raw_dropped_.fetch_add(n, std::memory_order_relaxed);
      return 0;
    }
    const size_t k = raw_ring_.try_push(samples, std::min<size_t>(n, UINT32_MAX));
    if (k > 0) {
      const RawChunk c{sample_rate, static_cast<uint32_t>(k), capture_time};
      raw_chunks_.try_push(&c, 1);
    }
    return k;
  }
  const size_t k = ring_.try_push(samples, n);
  if (k > 0) {
    const Anchor a{produced_, capture_time};
    anchors_ring_.try_push(&a, 1);
  }
  produced_ += static_cast<int64_t>(k);
  return k;
}

uint64_t LiveCapture::dropped() const {
  return ring_.dropped() + raw_ring_.dropped() + raw_dropped_.load(std::memory_order_relaxed);
}

SampleGuardCounts LiveCapture::guarded() const {
  return {nonfinite_.load(std::memory_order_relaxed), clipped_.load(std::memory_order_relaxed)};
}

// Live input is never fatal: a NaN from the host becomes silence and is counted.
void LiveCapture::clean(float* samples, size_t k) {
  SampleGuardCounts g;
  if (guard_samples(samples, k, g)) {
    nonfinite_.fetch_add(g.nonfinite, std::memory_order_relaxed);
    clipped_.fetch_add(g.clipped, std::memory_order_relaxed);
  }
}

void LiveCapture::emit(float* samples, size_t k, const Sink& sink) {
  clean(samples, k);
  consumed_ += static_cast<int64_t>(k);
  sink(samples, k, sample_time(consumed_ - 1));
}

// Each push's capture time anchors the first 16 kHz sample made from it. `done`: the host has
// finished, so once everything it pushed is taken, the filter's tail is flushed.
void LiveCapture::drain_raw(bool done, const Sink& sink) {
  RawChunk c;
  while (raw_chunks_.try_pop(&c, 1) == 1) {
    // A new rate: the old filter's tail belongs before it.
    if (rate_.set_rate(c.rate, resampled_) && !resampled_.empty()) emit(resampled_.data(), resampled_.size(), sink);
    anchors_.push_back({consumed_, c.time});
    for (size_t left = c.count; left > 0;) {
      const size_t k = raw_ring_.try_pop(raw_scratch_.data(), std::min(left, raw_scratch_.size()));
      if (k == 0) break;  // cannot happen: the samples were pushed before their record
      left -= k;
      clean(raw_scratch_.data(), k);  // before the filter, which would spread a NaN over its length
      rate_.process(raw_scratch_.data(), k, resampled_);
      if (!resampled_.empty()) emit(resampled_.data(), resampled_.size(), sink);
    }
  }
  if (done && rate_.filtering() && raw_chunks_.size() == 0) {
    rate_.flush(resampled_);
    if (!resampled_.empty()) emit(resampled_.data(), resampled_.size(), sink);
  }
}

bool LiveCapture::drain(const Sink& sink) {
  if (ended_) return false;
  // Read before draining: when the host has finished, everything it pushed is in the rings now.
  const bool done = input_done_.load(std::memory_order_acquire);
  Anchor a;
  auto drain_ring = [&] {
    while (anchors_ring_.try_pop(&a, 1) == 1) anchors_.push_back(a);
    for (;;) {
      const size_t k = ring_.try_pop(scratch_.data(), scratch_.size());
      if (k == 0) break;
      emit(scratch_.data(), k, sink);
    }
  };
  drain_ring();
  drain_raw(done, sink);
  if (done && ring_.size() == 0 && raw_chunks_.size() == 0) {
    drain_ring();  // the producer stopped before input_done_ was set: this takes its last push
    ended_ = true;
    return true;
  }
  return false;
}

double LiveCapture::sample_time(int64_t s) const {
  if (anchors_.empty()) return now_seconds();
  // Latest anchor at or before s (anchors are in sample order).
  const Anchor* best = &anchors_.front();
  for (size_t i = anchors_.size(); i-- > 0;)
    if (anchors_[i].sample <= s) {
      best = &anchors_[i];
      break;
    }
  return best->time + static_cast<double>(s - best->sample) / kAudioRate;
}

void LiveCapture::forget_before(int64_t s) {
  while (anchors_.size() > 1 && anchors_[1].sample <= s) anchors_.pop_front();
}

}  // namespace motus
