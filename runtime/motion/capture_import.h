// Importers for the NumPy capture layouts, in C++ so `motus convert` reads every supported
// format directly. They mirror training/motus_train/importers.py number for number
// (tests/python/test_motion_importers.py runs both and compares):
//   - BEAT2 / AMASS SMPL-X .npz: poses (T,165) axis-angle for 55 joints, trans (T,3);
//   - ZEGGS 9-joint .npy: (T,9,7) global position (m) + quaternion (x,y,z,w) per joint.
#pragma once
#include <string>

#include "runtime/motion/source_skeleton.h"

namespace motus {

// SMPL-X's rest pose is a T-pose with identity local rotations, like the canonical skeleton, so
// local rotations copy across joint for joint (jaw and eyes dropped; face marked missing). No
// body model files: the root is `trans` plus an approximate neutral pelvis offset; Z-up (AMASS)
// files are turned Y-up.
MotionClip read_smplx_npz(const std::string& path);

// Offsets come from the data (mean parent-frame segment), then the generic retargeter.
MotionClip read_zeggs9_npy(const std::string& path);

// Any supported motion file by extension: .bvh, .npz (SMPL-X), .npy (ZEGGS 9-joint).
MotionClip read_motion_file(const std::string& path, const ConvertOptions& opt = {});

}  // namespace motus
