// The VMC sender as a pose consumer: `motus live --vmc HOST:PORT` adds one to the Pipeline.
// on_pose() runs on the scheduler thread and only converts and queues; the network work is on
// the sender's own thread (vmc_sender.h). Given the user's avatar (`motus live --avatar A.vrm`),
// each pose is first retargeted onto its rest pose and proportions with the Ceres solver (about
// a millisecond per frame on one core) and sent as that avatar's bones; the solve runs on the
// sink's own thread behind a small queue, so the motion tick never waits on it.
#pragma once
#include <memory>
#include <string>
#include <thread>

#include "runtime/motion/retarget_solver.h"
#include "runtime/stream/pose_stream.h"
#include "runtime/vtuber/vmc_sender.h"

namespace motus::vtuber {

class VmcSink : public PoseSink {
 public:
  explicit VmcSink(const VmcOptions& options);
  // Retargets onto `avatar` (throws InputError when the solver cannot use it).
  VmcSink(const VmcOptions& options, RetargetSkeleton avatar, RetargetOptions retarget = {});
  ~VmcSink() override;
  // Never blocks on the solver: with an avatar, the pose goes into the solver's queue (the
  // oldest dropped and counted when it falls behind) and the retargeting runs on the sink's own
  // thread, not the caller's motion tick.
  void on_pose(const TimedPose& pose) override;
  // Solves and sends what is queued and stops (stats() are final after this). Idempotent.
  void close();
  bool retargeting() const { return retargeter_ != nullptr; }
  VmcStats stats() const;
  const VmcOptions& options() const { return sender_.options(); }

 private:
  void solve_loop();
  void add_face(VmcFrame& f, const FaceWeights& face) const;
  // The canonical stream's LeftEye / RightEye bones (the retargeted one sends its avatar's own,
  // add_retargeted_eyes).
  void add_eyes(VmcFrame& f, const FaceWeights& face) const;
  // Declared before the sender: queued frames name the avatar's bones until the sender's
  // destructor has flushed them.
  std::unique_ptr<Retargeter> retargeter_;
  VmcSender sender_;
  PoseQueue solve_queue_{8};  // ~130 ms at 60 poses/s: a solver that stalls longer drops the oldest
  std::thread solver_;
};

// Default 127.0.0.1:39539 at 60 Hz. Throws InputError on a bad host, port or rate.
std::unique_ptr<VmcSink> make_vmc_sink(const std::string& host = "127.0.0.1", int port = 39539,
                                       double rate_hz = 60.0);

// Parses "HOST:PORT", "HOST" (port 39539), ":PORT" (host 127.0.0.1) or "[v6addr]:PORT" into
// options; throws InputError naming the text.
VmcOptions parse_vmc_target(const std::string& text);

}  // namespace motus::vtuber
