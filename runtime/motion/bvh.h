// BVH: parse any channel/rotation order, translation channels on any joint, any unit; import
// retargeted onto the canonical skeleton; export canonical motion in the layout Blender and
// most tools read (ROOT Hips with 6 channels, joints with 3, ZXY rotation order, centimetres).
#pragma once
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
void write_bvh(const MotionClip& clip, const std::string& path);

}  // namespace motus
