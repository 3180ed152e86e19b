// BVH: parse any channel/rotation order, translation channels on any joint, any unit; import
// retargeted onto the canonical skeleton; export canonical motion in the layout Blender and
// most tools read (ROOT Hips with 6 channels, joints with 3, ZXY rotation order, centimetres).
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "runtime/motion/source_skeleton.h"

namespace motus {

struct BvhData {
  SourceSkeleton skeleton;
  SourceMotion motion;
};

// Throws InputError naming `source` and the problem (missing braces, frame count and row
// mismatches, wrong channel counts, NaN or absurd values, zero frames, no ROOT ...).
BvhData parse_bvh(std::string_view text, const std::string& source);
BvhData load_bvh(const std::string& path);

// parse + auto_map_bones + to_canonical.
MotionClip read_bvh(const std::string& path, const ConvertOptions& opt = {});
MotionClip bvh_to_canonical(const BvhData& bvh, const std::string& source, const ConvertOptions& opt = {});

std::string bvh_text(const MotionClip& clip);
void write_bvh(const MotionClip& clip, const std::string& path);  // BvhStreamWriter over the clip

// Writes canonical motion frame by frame, so an hour of generated motion never sits in memory:
// the hierarchy and a fixed-width "Frames:" field go out first, each write() appends one line,
// and close() patches the frame count in place. Same text as bvh_text() for the same poses.
class BvhStreamWriter {
 public:
  BvhStreamWriter(const std::string& path, double fps);  // throws RuntimeError if it cannot write
  ~BvhStreamWriter();                                     // closes if still open (errors swallowed)
  BvhStreamWriter(const BvhStreamWriter&) = delete;
  BvhStreamWriter& operator=(const BvhStreamWriter&) = delete;

  void write(const Pose& pose);  // one frame; pose.rotations must hold kCanonicalBones entries
  // Patches the frame count and closes. Zero frames: removes the file and throws InputError
  // (a BVH must have frames).
  void close();
  int64_t frames() const { return frames_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  long frames_field_ = 0;  // file offset of the frame count digits
  int64_t frames_ = 0;
};

}  // namespace motus
