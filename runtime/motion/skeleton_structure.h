// Finding the humanoid in a capture skeleton by its shape, for rigs whose joint names follow no
// convention motus knows (numbered joints, other tools' prefixes): the two lowest leaves are the
// feet and the highest the top of the head, the joint where their chains meet is the Hips, the
// two leaves reaching farthest out sideways are the hands, and along each chain the joints are
// told apart by the rest pose's proportions (upper arm to forearm, thigh to shin, neck to head)
// compared with the canonical skeleton's. Left is found from the facing the toes give.
#pragma once
#include "runtime/motion/source_skeleton.h"

namespace motus {

// Every canonical bone the structure identifies (-1 elsewhere; all -1 when it finds no
// humanoid). The rest offsets are tried first, then, with `motion`, the pose of its first frame
// (for rigs whose offsets all point along one axis and whose rotations make the body's shape).
// `up_axis` / `up_sign` as in ConvertOptions.
BoneMap map_bones_by_structure(const SourceSkeleton& skel, const SourceMotion* motion = nullptr, int up_axis = 1,
                               int up_sign = 1);

}  // namespace motus
