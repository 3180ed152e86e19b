// The VMC sender thread: the runtime hands it frames through a small bounded queue and never
// waits on the network. Frames arriving faster than the send rate are merged (the newest
// wins, counted as `skipped`); a full queue drops the oldest frame (counted as `dropped`).
#pragma once
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include "runtime/motion/face_weights.h"
#include "runtime/stream/latency_stats.h"
#include "runtime/vtuber/udp_socket.h"
#include "runtime/vtuber/vmc_packet.h"

namespace motus::vtuber {

struct VmcOptions {
  std::string host = "127.0.0.1";
  int port = 39539;      // the VMC receiver ("Marionette") default port
  double rate_hz = 60.0; // upper bound on frames per second, 30..60 per the protocol's practice
  size_t queue = 8;      // frames held between the runtime and the sender thread
  bool bundle = true;    // false: one OSC message per datagram (receivers without bundle support)
  // Expression names for /VMC/Ext/Blend/Val: VRM 0.x presets (A, I, U, E, O, Blink, Joy, ...:
  // what VSeeFace, VNyan, Warudo read), VRM 1.0 names (aa, ih, ..., happy), or none sent.
  enum class BlendNames { kVrm0, kVrm1, kOff } blend_names = BlendNames::kVrm0;
  // The eyes' look: the four Look* blends (with blend_names) at these ranges, and LeftEye /
  // RightEye bones turned at these (the stream without an avatar: VRM 1.0's defaults; with one,
  // its own LookAt ranges, face_weights.h). Receivers apply whichever their avatar has.
  LookRanges look_blends = LookRanges::expressions();
  LookRanges look_bones = LookRanges::bones();
};

struct VmcStats {
  uint64_t frames_sent = 0;
  uint64_t datagrams_sent = 0;
  uint64_t send_errors = 0;  // datagrams the kernel could not send (buffer full, no route)
  uint64_t refused = 0;      // datagrams not sent because the receiver's port is closed (ICMP)
  uint64_t dropped = 0;      // frames lost because the queue was full
  uint64_t skipped = 0;      // frames superseded by a newer one within one send period
  // Speech captured -> the frame's last datagram handed to the kernel, over frames that carry
  // a capture time.
  LatencySummary latency;
  // Pose published -> last datagram sent: what the VMC path itself adds.
  LatencySummary hop;
  // The speech the mouth shows captured -> its Blend/Apply sent (live: lip sync's short path).
  LatencySummary mouth;
};

class VmcSender {
 public:
  // Throws InputError for a bad host/port or a rate outside 1..240 Hz.
  explicit VmcSender(const VmcOptions& options);
  ~VmcSender();  // close()
  // Sends what is queued, then stops the thread; later pushes are dropped. Idempotent.
  void close();
  VmcSender(const VmcSender&) = delete;
  VmcSender& operator=(const VmcSender&) = delete;

  // Never blocks on I/O: copies the frame into the queue and returns.
  void push(VmcFrame frame);
  VmcStats stats() const;
  const VmcOptions& options() const { return options_; }

 private:
  void run();

  VmcOptions options_;
  UdpSocket socket_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<VmcFrame> queue_;
  bool stop_ = false;
  std::atomic<uint64_t> frames_sent_{0}, datagrams_sent_{0}, send_errors_{0}, refused_{0}, dropped_{0}, skipped_{0};
  mutable std::mutex latency_mu_;
  LatencyStats latency_, hop_, mouth_;
  std::thread thread_;
};

}  // namespace motus::vtuber
