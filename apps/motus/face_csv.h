// `--out-face X.csv`: the face of every published pose, one row a frame, streamed to disk as the
// poses go out (memory stays flat): the time, the ten presets (VRM 0.x names), the four Look*
// weights (VRM 1.0 default ranges) and the look itself (yaw and pitch, degrees, relative to the
// head). For driving a face elsewhere (a DCC tool, a game) in time with the BVH.
#pragma once
#include <cstdio>
#include <string>

#include "runtime/stream/pose_stream.h"

namespace motus::cli {

class FaceCsvSink : public PoseSink {
 public:
  explicit FaceCsvSink(const std::string& path);  // throws InputError when it cannot be written
  ~FaceCsvSink() override;
  void on_pose(const TimedPose& tp) override;
  void on_end() override { close(); }
  void close();
  long long rows() const { return rows_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  long long rows_ = 0;
};

}  // namespace motus::cli
