// The VMC sender as a pose consumer: `motus live --vmc HOST:PORT` adds one to the Pipeline.
// on_pose() runs on the scheduler thread and only converts and queues; the network work is on
// the sender's own thread (vmc_sender.h).
#pragma once
#include <memory>
#include <string>

#include "runtime/stream/pose_stream.h"
#include "runtime/vtuber/vmc_sender.h"

namespace motus::vtuber {

class VmcSink : public PoseSink {
 public:
  explicit VmcSink(const VmcOptions& options);
  void on_pose(const TimedPose& pose) override;
  VmcStats stats() const { return sender_.stats(); }
  const VmcOptions& options() const { return sender_.options(); }

 private:
  VmcSender sender_;
};

// Default 127.0.0.1:39539 at 60 Hz. Throws InputError on a bad host, port or rate.
std::unique_ptr<VmcSink> make_vmc_sink(const std::string& host = "127.0.0.1", int port = 39539,
                                       double rate_hz = 60.0);

// Parses "HOST:PORT", "HOST" (port 39539), ":PORT" (host 127.0.0.1) or "[v6addr]:PORT" into
// options; throws InputError naming the text.
VmcOptions parse_vmc_target(const std::string& text);

}  // namespace motus::vtuber
