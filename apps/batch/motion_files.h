// Writing a rendered clip to the files a batch item asks for (BVH, NPZ, MP4), each one atomic:
// written beside its final name under a temporary one and committed with a rename that never
// replaces an existing file. A reader therefore sees a whole file or none, a crashed or killed
// worker leaves only a temporary behind, and two workers racing on one item cannot both commit.
#pragma once
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "runtime/motion/clip.h"
#include "runtime/motion/face_weights.h"

namespace motus::batch {

// A temporary path beside `final_path` that keeps its extension (the video writer picks the
// container from it): DIR/.NAME.tmp-PID-N.EXT.
std::string temp_path_for(const std::string& final_path);

// Moves `tmp` to `final_path` unless that exists. Returns false (and removes `tmp`) when another
// writer committed it first; throws RuntimeError when the rename fails for any other reason.
bool commit_file(const std::string& tmp, const std::string& final_path);

// The writers below write to `path` directly (commit_file makes them atomic).
void write_bvh_file(const MotionClip& clip, const std::string& path);

// NumPy .npz: rotations (T, J, 4) float32 local quaternions x, y, z, w (canonical skeleton,
// right-handed, Y up); root_position (T, 3) float32 metres; face (T, K) float32; fps (float64);
// bones (J,) and face_names (K,) as unicode strings. np.load reads it without pickles.
void write_npz_file(const MotionClip& clip, std::span<const FaceWeights> faces, const std::string& path);

struct VideoSpec {
  std::string avatar;          // .vrm / .glb; empty = the built-in default avatar
  int width = 1280, height = 720;
  std::string audio_path;      // speech to mux in; empty = silent
};

// Renders the clip (retargeted onto `spec.avatar` as `motus render --avatar` does) to `path`.
void write_video_file(const MotionClip& clip, std::span<const FaceWeights> faces, const VideoSpec& spec,
                      const std::string& path);

}  // namespace motus::batch
