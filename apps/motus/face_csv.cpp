#include "apps/motus/face_csv.h"

#include "runtime/error.h"
#include "runtime/motion/face_weights.h"

namespace motus::cli {

FaceCsvSink::FaceCsvSink(const std::string& path) : path_(path), f_(std::fopen(path.c_str(), "w")) {
  if (!f_) throw InputError(path, "cannot write the face file");
  std::fputs("time", f_);
  for (const char* n : kFacePresetNames) std::fprintf(f_, ",%s", n);
  for (const char* n : kLookNames) std::fprintf(f_, ",%s", n);
  std::fputs(",gaze_yaw,gaze_pitch\n", f_);
}

FaceCsvSink::~FaceCsvSink() { close(); }

void FaceCsvSink::on_pose(const TimedPose& tp) {
  if (!f_) return;
  std::fprintf(f_, "%.4f", tp.time);
  for (float w : tp.face.w) std::fprintf(f_, ",%.4f", w);
  for (float w : look_weights(tp.face)) std::fprintf(f_, ",%.4f", w);
  std::fprintf(f_, ",%.3f,%.3f\n", tp.face.gaze_yaw, tp.face.gaze_pitch);
  ++rows_;
}

void FaceCsvSink::close() {
  if (f_) std::fclose(f_);
  f_ = nullptr;
}

}  // namespace motus::cli
