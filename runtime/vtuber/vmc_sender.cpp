#include "runtime/vtuber/vmc_sender.h"

#include <chrono>
#include <cmath>

#include "runtime/clock.h"
#include "runtime/error.h"

namespace motus::vtuber {

using Clock = std::chrono::steady_clock;

VmcSender::VmcSender(const VmcOptions& options)
    : options_(options), socket_(options.host, options.port) {
  if (!(options_.rate_hz >= 1.0 && options_.rate_hz <= 240.0))
    throw ArgumentError("vmc_rate", ": must be 1..240 Hz, got " + std::to_string(options_.rate_hz));
  if (options_.queue == 0) options_.queue = 1;
  thread_ = std::thread([this] { run(); });
}

VmcSender::~VmcSender() { close(); }

void VmcSender::close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void VmcSender::push(VmcFrame frame) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (queue_.size() >= options_.queue) {
      queue_.pop_front();
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    queue_.push_back(std::move(frame));
  }
  cv_.notify_one();
}

VmcStats VmcSender::stats() const {
  VmcStats s;
  s.frames_sent = frames_sent_.load();
  s.datagrams_sent = datagrams_sent_.load();
  s.send_errors = send_errors_.load();
  s.refused = refused_.load();
  s.dropped = dropped_.load();
  s.skipped = skipped_.load();
  std::lock_guard<std::mutex> lock(latency_mu_);
  s.latency = latency_.summary();
  s.hop = hop_.summary();
  s.mouth = mouth_.summary();
  return s;
}

void VmcSender::run() {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.rate_hz));
  auto next_send = Clock::now();
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (queue_.empty() && stop_) return;
    // Hold to the rate: frames that arrive before the next slot merge into the newest.
    if (!stop_) cv_.wait_until(lock, next_send, [this] { return stop_; });
    if (queue_.empty()) continue;
    skipped_.fetch_add(queue_.size() - 1, std::memory_order_relaxed);
    VmcFrame frame = std::move(queue_.back());
    queue_.clear();
    lock.unlock();
    for (const auto& d : encode_vmc_frame(frame, kVmcMaxDatagram, options_.bundle)) {
      switch (socket_.send(d.data(), d.size())) {
        case UdpSocket::SendResult::kSent: datagrams_sent_.fetch_add(1, std::memory_order_relaxed); break;
        case UdpSocket::SendResult::kRefused: refused_.fetch_add(1, std::memory_order_relaxed); break;
        case UdpSocket::SendResult::kFailed: send_errors_.fetch_add(1, std::memory_order_relaxed); break;
      }
    }
    if (!std::isnan(frame.capture_time) || !std::isnan(frame.publish_time)) {
      const double sent = now_seconds();
      std::lock_guard<std::mutex> l(latency_mu_);
      if (!std::isnan(frame.capture_time)) latency_.add(sent - frame.capture_time);
      if (!std::isnan(frame.publish_time)) hop_.add(sent - frame.publish_time);
      if (!std::isnan(frame.mouth_capture_time) && !frame.blends.empty()) mouth_.add(sent - frame.mouth_capture_time);
    }
    frames_sent_.fetch_add(1, std::memory_order_relaxed);
    next_send = std::max(next_send + period, Clock::now());
    lock.lock();
  }
}

}  // namespace motus::vtuber
