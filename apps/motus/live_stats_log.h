// `motus live --stats-log F --stats-every S`: one JSON line every S seconds of a long run, so a
// soak can show that memory stays flat and latency stays put over an hour, not just report the
// whole-run percentiles at the end (--stats-json). Each line holds that interval's latency
// percentiles, the run's counters so far and the process's resident memory.
#pragma once
#include <cstdio>
#include <mutex>
#include <string>

#include "runtime/stream/latency_stats.h"
#include "runtime/stream/pipeline.h"
#include "runtime/stream/pose_stream.h"

namespace motus::cli {

class LiveStatsLog : public PoseSink {
 public:
  // Opens (truncates) `path`; throws InputError when it cannot.
  LiveStatsLog(const std::string& path, double every_s);
  ~LiveStatsLog() override;
  // On the tick thread: the pose's capture -> publication time joins the current interval.
  void on_pose(const TimedPose& tp) override;
  // Called by the main thread as often as it likes: writes a line when an interval is over.
  void maybe_write(const Pipeline& p, double now);
  // The last, partial interval (at the end of the run).
  void write_final(const Pipeline& p, double now);

 private:
  void write_line(const Pipeline& p, double now);
  std::FILE* f_ = nullptr;
  std::string path_;
  double every_, t_start_ = -1, t_last_ = -1;
  std::mutex mu_;
  LatencyStats interval_;
};

// Resident set size of this process, MB (/proc/self/statm); 0 where unavailable.
double resident_mb();

}  // namespace motus::cli
