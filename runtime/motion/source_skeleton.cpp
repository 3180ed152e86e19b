#include "runtime/motion/source_skeleton.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>

#include <glm/gtx/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/motion/fk.h"
#include "runtime/motion/skeleton_structure.h"

namespace motus {
namespace {

enum Side { kNone, kLeft, kRight };

struct NameParts {
  Side side = kNone;
  std::string base;  // lower case, letters and digits only, prefixes and side removed
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool starts(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }
bool ends(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}
std::string alnum(const std::string& s) {
  std::string o;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c))) o += c;
  return o;
}

const std::vector<std::string> kKnownBases = {
    "hip", "hipjoint", "hand", "fingers", "thumb", "shoulder", "collar", "clavicle", "arm", "upperarm",
    "forearm", "lowerarm", "elbow", "wrist", "upleg", "upperleg", "leg", "lowerleg", "knee", "ankle", "foot",
    "toe", "toes", "toebase", "thigh", "calf", "index", "middle", "ring", "pinky", "little", "eye"};

NameParts split_name(const std::string& raw) {
  std::string s = lower(raw);
  if (auto c = s.find_last_of(':'); c != std::string::npos) s = s.substr(c + 1);
  for (const char* p : {"cc_base_", "mixamorig", "joint_", "b_", "def-", "def_", "bip01_", "bip01 ", "bip001 "})
    if (starts(s, p)) s = s.substr(std::string(p).size());
  NameParts n;
  if (starts(s, "left")) n.side = kLeft, s = s.substr(4);
  else if (starts(s, "right")) n.side = kRight, s = s.substr(5);
  else if (ends(s, "_left") || ends(s, ".left")) n.side = kLeft, s = s.substr(0, s.size() - 5);
  else if (ends(s, "_right") || ends(s, ".right")) n.side = kRight, s = s.substr(0, s.size() - 6);
  else if (starts(s, "l_") || starts(s, "l.") || starts(s, "l ")) n.side = kLeft, s = s.substr(2);
  else if (starts(s, "r_") || starts(s, "r.") || starts(s, "r ")) n.side = kRight, s = s.substr(2);
  else if (ends(s, "_l") || ends(s, ".l") || ends(s, " l")) n.side = kLeft, s = s.substr(0, s.size() - 2);
  else if (ends(s, "_r") || ends(s, ".r") || ends(s, " r")) n.side = kRight, s = s.substr(0, s.size() - 2);
  n.base = alnum(s);
  if (n.side == kNone && n.base.size() > 1 && (n.base[0] == 'l' || n.base[0] == 'r')) {
    // CMU style "lhand", "rhipjoint": a side letter glued to a known base name
    std::string rest = n.base.substr(1);
    for (const auto& k : kKnownBases)
      if (starts(rest, k)) {
        n.side = n.base[0] == 'l' ? kLeft : kRight;
        n.base = rest;
        break;
      }
  }
  if (starts(n.base, "hand") && n.base.size() > 4 && !std::isdigit(static_cast<unsigned char>(n.base[4])))
    n.base = n.base.substr(4);  // Mixamo "HandThumb1"
  return n;
}

bool is_ancestor(const SourceSkeleton& s, int anc, int j) {
  for (int p = j; p >= 0; p = s.parents[p])
    if (p == anc) return true;
  return false;
}

int depth(const SourceSkeleton& s, int j) {
  int d = 0;
  for (int p = s.parents[j]; p >= 0; p = s.parents[p]) ++d;
  return d;
}

const char* kFingers[] = {"Thumb", "Index", "Middle", "Ring", "Little"};
const char* kSegments[] = {"Proximal", "Intermediate", "Distal"};

// Canonical "primary child": the next bone along the chain (Hand -> MiddleProximal).
int primary_child(int c) {
  const Skeleton& k = canonical_skeleton();
  auto ch = k.children(c);
  if (ch.empty()) return -1;
  for (int x : ch)
    if (k.bones[x].name.find("MiddleProximal") != std::string::npos) return x;
  return ch[0];
}

glm::dvec3 canonical_rest_position(int c) {
  const Skeleton& k = canonical_skeleton();
  glm::dvec3 p(0.0);
  for (int b = c; b >= 0; b = k.bones[b].parent) p += glm::dvec3(k.bones[b].offset);
  return p;
}

// Nearest axis-aligned direction (rigs are axis aligned in their rest pose; snapping keeps a
// canonical export -> import exact).
glm::dvec3 snap_axis(const glm::dvec3& v, const glm::dvec3* exclude = nullptr) {
  int best = -1;
  double bv = -1;
  for (int a = 0; a < 3; ++a) {
    if (exclude && std::abs((*exclude)[a]) > 0.5) continue;
    if (std::abs(v[a]) > bv) bv = std::abs(v[a]), best = a;
  }
  glm::dvec3 o(0.0);
  o[best] = v[best] >= 0 ? 1.0 : -1.0;
  return o;
}

glm::dquat arc(glm::dvec3 a, glm::dvec3 b, const glm::dvec3& flip_axis) {
  if (glm::length(a) < 1e-12 || glm::length(b) < 1e-12) return glm::dquat(1, 0, 0, 0);
  a = glm::normalize(a), b = glm::normalize(b);
  if (glm::dot(a, b) < -1.0 + 1e-9) {
    // Opposite directions: turn half way about the given axis (made perpendicular to a).
    glm::dvec3 ax = flip_axis - glm::dot(flip_axis, a) * a;
    if (glm::length(ax) < 1e-9) ax = glm::cross(a, std::abs(a.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0));
    return glm::angleAxis(glm::pi<double>(), glm::normalize(ax));
  }
  return glm::rotation(a, b);
}

struct Plan {
  std::array<int, kCanonicalBones> driver{};          // source joint whose rotation drives the bone
  std::array<int, kCanonicalBones> target{};          // source joint at the bone's far end, -1 none
  std::array<glm::dvec3, kCanonicalBones> u_c{};      // canonical rest direction of the bone
  std::vector<glm::dquat> ref;                         // source joint -> canonical-world orientation in T-pose
  glm::dquat F{1, 0, 0, 0};                            // source world -> canonical world
  double scale = 1.0;
};

glm::dvec3 end_vector(const SourceSkeleton& s, int j, int* driver) {
  // The direction a leaf joint points: its End Site, else its first non-zero descendant.
  *driver = j;
  if (s.end_sites[j] && glm::length(*s.end_sites[j]) > 1e-9) return *s.end_sites[j];
  int kids = 0;
  for (int c = 0; c < s.size(); ++c) kids += s.parents[c] == j;
  if (kids != 1) return glm::dvec3(0.0);  // a branching joint (chest with arms) has no one direction
  std::vector<int> frontier{j};
  for (int guard = 0; guard < 8 && !frontier.empty(); ++guard) {
    std::vector<int> next;
    for (int f : frontier)
      for (int c = 0; c < s.size(); ++c)
        if (s.parents[c] == f) {
          if (glm::length(s.offsets[c]) > 1e-9) {
            *driver = f;
            return s.offsets[c];
          }
          next.push_back(c);
        }
    frontier = next;
  }
  return glm::dvec3(0.0);
}

double chain_length(const SourceSkeleton& s, int from, int to) {
  double l = 0;
  for (int j = to; j >= 0 && j != from; j = s.parents[j]) l += glm::length(s.offsets[j]);
  return l;
}

Plan make_plan(const SourceSkeleton& s, const BoneMap& map, const ConvertOptions& opt, const std::string& source) {
  const Skeleton& k = canonical_skeleton();
  Plan plan;
  plan.driver.fill(-1);
  plan.target.fill(-1);
  glm::dvec3 up_src(0.0);
  up_src[opt.up_axis] = opt.up_sign >= 0 ? 1.0 : -1.0;
  plan.F = glm::rotation(up_src, glm::dvec3(0, 1, 0));
  if (glm::dot(up_src, glm::dvec3(0, 1, 0)) < -0.5) plan.F = glm::angleAxis(glm::pi<double>(), glm::dvec3(1, 0, 0));

  // Zero-pose positions: every local rotation identity, so all frames coincide with the root's.
  std::vector<glm::dvec3> Z(s.size());
  for (int j = 0; j < s.size(); ++j) Z[j] = (s.parents[j] >= 0 ? Z[s.parents[j]] : glm::dvec3(0.0)) + s.offsets[j];
  auto src = [&](const char* name) { return map[bone_index(name)]; };
  const int hips = map[0];
  // The body's up: hips to the highest mapped trunk joint (ZEGGS 9-joint has no neck or head).
  const char* top_name = nullptr;
  for (const char* n : {"Neck", "Head", "UpperChest", "Chest", "Spine"})
    if (src(n) >= 0) {
      top_name = n;
      break;
    }
  if (!top_name) throw InputError(source, "no spine, neck or head joint mapped: cannot tell the body's up");
  const int top = src(top_name);
  glm::dvec3 up_l = Z[top] - Z[hips];
  glm::dvec3 left_l = (src("LeftUpperLeg") >= 0 && src("RightUpperLeg") >= 0)
                          ? Z[src("LeftUpperLeg")] - Z[src("RightUpperLeg")]
                          : Z[src("LeftUpperArm")] - Z[src("RightUpperArm")];
  glm::dvec3 up_a = snap_axis(up_l);
  glm::dvec3 left_a = snap_axis(left_l, &up_a);
  glm::dmat3 B(left_a, up_a, glm::cross(left_a, up_a));  // columns: canonical axes in the hips' frame
  if (std::abs(glm::determinant(B) - 1.0) > 1e-6) throw InputError(source, "cannot tell the body's left from its up");

  for (int c = 0; c < kCanonicalBones; ++c) {
    if (map[c] < 0) continue;
    if (c == 0) {
      plan.driver[0] = hips;
      continue;
    }
    int pc = primary_child(c);
    while (pc >= 0 && map[pc] < 0) pc = primary_child(pc);
    if (pc >= 0 && is_ancestor(s, map[c], map[pc]) && map[pc] != map[c]) {
      plan.target[c] = map[pc];
      plan.driver[c] = s.parents[map[pc]];
      plan.u_c[c] = canonical_rest_position(pc) - canonical_rest_position(c);
    } else {
      int drv;
      glm::dvec3 e = end_vector(s, map[c], &drv);
      plan.driver[c] = drv;
      int kc = primary_child(c);
      plan.u_c[c] = kc >= 0 ? canonical_rest_position(kc) - canonical_rest_position(c)
                            : (k.bones[c].tip ? glm::dvec3(*k.bones[c].tip) : glm::dvec3(0.0));
      if (glm::length(e) < 1e-9) plan.u_c[c] = glm::dvec3(0.0);  // no direction known: follow the driver
    }
  }

  // The source's T-pose reference: the hips frame from B, then every driver swung (minimal
  // rotation from its zero-pose direction) onto its canonical rest direction.
  std::vector<int> drives(s.size(), -1);
  for (int c = 1; c < kCanonicalBones; ++c)
    if (plan.driver[c] >= 0 && glm::length(plan.u_c[c]) > 0) drives[plan.driver[c]] = c;
  plan.ref.assign(s.size(), glm::dquat(1, 0, 0, 0));
  for (int j = 0; j < s.size(); ++j) {
    if (j == hips) {
      plan.ref[j] = glm::quat_cast(glm::transpose(B));
      continue;
    }
    glm::dquat parent = s.parents[j] >= 0 ? plan.ref[s.parents[j]] : glm::dquat(1, 0, 0, 0);
    glm::dquat swing(1, 0, 0, 0);
    if (drives[j] >= 0 && is_ancestor(s, hips, j)) {
      int c = drives[j];
      glm::dvec3 a;
      if (plan.target[c] >= 0) {
        a = s.offsets[plan.target[c]];
      } else {
        int drv;
        a = end_vector(s, map[c], &drv);
      }
      glm::dvec3 b = glm::inverse(parent) * plan.u_c[c];
      swing = arc(a, b, glm::inverse(parent) * glm::dvec3(1, 0, 0));
    }
    plan.ref[j] = parent * swing;
  }

  // Root translation scale: canonical over source leg length; without legs the arm (upper arm
  // to wrist: trunk joints are placed too differently between rigs), else the trunk.
  auto bone_len = [&](const char* n) { return glm::length(glm::dvec3(k.bones[bone_index(n)].offset)); };
  if (src("LeftUpperLeg") >= 0 && src("LeftFoot") >= 0) {
    double l = chain_length(s, src("LeftUpperLeg"), src("LeftFoot"));
    plan.scale = l > 1e-9 ? (bone_len("LeftLowerLeg") + bone_len("LeftFoot")) / l : 1.0;
  } else if (src("LeftUpperArm") >= 0 && src("LeftHand") >= 0 && is_ancestor(s, src("LeftUpperArm"), src("LeftHand"))) {
    double l = chain_length(s, src("LeftUpperArm"), src("LeftHand"));
    plan.scale = l > 1e-9 ? (bone_len("LeftLowerArm") + bone_len("LeftHand")) / l : 1.0;
  } else {
    double l = chain_length(s, hips, top);
    double canon = glm::length(canonical_rest_position(bone_index(top_name)) - canonical_rest_position(0));
    plan.scale = l > 1e-9 ? canon / l : 1.0;
  }
  return plan;
}

void source_fk(const SourceSkeleton& s, const SourceMotion& m, int t, std::vector<glm::dquat>& G,
               std::vector<glm::dvec3>& P) {
  G.resize(s.size());
  P.resize(s.size());
  const size_t base = static_cast<size_t>(t) * s.size();
  for (int j = 0; j < s.size(); ++j) {
    int p = s.parents[j];
    if (p < 0) {
      G[j] = m.local[base + j];
      P[j] = m.translation[base + j];
    } else {
      G[j] = G[p] * m.local[base + j];
      P[j] = P[p] + G[p] * m.translation[base + j];
    }
  }
}

double angle_about(const glm::dquat& q, const glm::dvec3& axis) {
  return 2.0 * std::atan2(glm::dot(glm::dvec3(q.x, q.y, q.z), axis), q.w);
}

glm::dvec3 canonical_direction(int c) {
  const Skeleton& k = canonical_skeleton();
  int kc = primary_child(c);
  glm::dvec3 d = kc >= 0 ? canonical_rest_position(kc) - canonical_rest_position(c)
                         : (k.bones[c].tip ? glm::dvec3(*k.bones[c].tip) : glm::dvec3(0.0));
  return glm::length(d) > 1e-12 ? glm::normalize(d) : d;
}

// Hinge joints fix the twist of the bone above them: the elbow flexes the forearm toward the
// front, the knee the shin toward the back, about an axis fixed in the upper arm / thigh
// (anatomical frames are defined the same way). `flex` is that direction in the canonical T-pose.
struct Hinge {
  const char* bone;
  const char* child;
  glm::dvec3 flex;
};
const Hinge kHinges[] = {{"LeftUpperArm", "LeftLowerArm", {0, 0, 1}},
                         {"RightUpperArm", "RightLowerArm", {0, 0, 1}},
                         {"LeftUpperLeg", "LeftLowerLeg", {0, 0, -1}},
                         {"RightUpperLeg", "RightLowerLeg", {0, 0, -1}}};

// The twist about `u` (the bone's canonical direction) that turns the clip's measured hinge
// axis onto the canonical one, or nullopt when the clip barely bends the joint (the axis is
// then unknown). The measured axis is the mean of u x d over frames, d the child's direction in
// the bone's frame: its length is the sine of the bend, so bent frames dominate; a hinge bends
// one way only, so a real one sums coherently.
std::optional<double> hinge_twist(const MotionClip& clip, int c, int child, const glm::dvec3& u,
                                  const glm::dvec3& flex) {
  const glm::dvec3 uh = canonical_direction(child);
  glm::dvec3 sum(0.0);
  double mag = 0;
  for (int t = 0; t < clip.frames(); ++t) {
    glm::dvec3 n = glm::cross(u, glm::dquat(clip.rot(t, child)) * uh);
    sum += n;
    mag += glm::length(n);
  }
  sum -= glm::dot(sum, u) * u;
  const double T = std::max(1, clip.frames());
  // Mean bend under ~6 degrees, or bends that cancel (not a hinge): no reliable axis.
  if (mag / T < 0.1 || glm::length(sum) < 0.5 * mag) return std::nullopt;
  const glm::dvec3 want = glm::normalize(glm::cross(u, flex));
  const glm::dvec3 have = glm::normalize(sum);
  (void)c;
  return std::atan2(glm::dot(u, glm::cross(want, have)), glm::dot(want, have));
}

// The rest alignment swings each bone onto its canonical direction, which leaves the twist
// about the bone as the source rig had it. Twists are set per bone, parent first:
//  - a bone above a hinge (upper arm, thigh) takes the twist that puts the clip's elbow / knee
//    axis on the canonical one (continuous: CMU's elbow axes are not axis aligned), and its
//    hinge child the same twist, so the joint's rotation axis carries over;
//  - other bones (and hinges the clip never bends) keep their swing unless the clip-mean twist
//    relative to the parent exceeds 67.5 degrees: people's mean twist about a bone is well
//    inside +-45, so that is a rig axis offset (Maya orients, mirrored sides), removed in
//    whole quarter turns.
// Directions are unchanged by construction (every correction turns a bone about its own axis).
void align_twists(MotionClip& clip, const Plan& plan) {
  const Skeleton& k = canonical_skeleton();
  std::array<glm::dquat, kCanonicalBones> T;
  T.fill(glm::dquat(1, 0, 0, 0));
  std::array<std::optional<double>, kCanonicalBones> base{};  // hinge-derived twist per bone
  for (const Hinge& h : kHinges) {
    const int c = bone_index(h.bone), ch = bone_index(h.child);
    if (plan.driver[c] < 0 || plan.driver[ch] < 0) continue;
    if (auto phi = hinge_twist(clip, c, ch, canonical_direction(c), h.flex)) base[c] = base[ch] = *phi;
  }
  auto apply = [&](int c) {
    const glm::dquat Tp_inv = glm::inverse(T[k.bones[c].parent]);
    for (int t = 0; t < clip.frames(); ++t)
      clip.rot(t, c) = glm::quat(glm::normalize(Tp_inv * glm::dquat(clip.rot(t, c)) * T[c]));
  };
  for (int c = 1; c < kCanonicalBones; ++c) {
    const glm::dvec3 axis = canonical_direction(c);
    if (plan.driver[c] < 0 || glm::length(axis) < 1e-12) {
      T[c] = T[k.bones[c].parent];  // no direction of its own: the bone keeps its parent's correction
      apply(c);
      continue;
    }
    const bool hinge_parent = std::any_of(std::begin(kHinges), std::end(kHinges),
                                          [&](const Hinge& h) { return bone_index(h.bone) == c; });
    const glm::dquat B = glm::angleAxis(base[c].value_or(0.0), axis);
    double quarter = 0.0;
    if (!(hinge_parent && base[c])) {
      const glm::dquat Tp_inv = glm::inverse(T[k.bones[c].parent]);
      double sx = 0, sy = 0;
      for (int t = 0; t < clip.frames(); ++t) {
        const double a = angle_about(Tp_inv * glm::dquat(clip.rot(t, c)) * B, axis);
        sx += std::cos(a), sy += std::sin(a);
      }
      const double mean = std::atan2(sy, sx);
      if (std::abs(mean) > glm::radians(67.5)) quarter = std::round(mean / (glm::pi<double>() / 2));
    }
    // The correction takes the measured mean twist away: it turns by minus the quarter turns.
    T[c] = B * glm::angleAxis(-quarter * glm::pi<double>() / 2, axis);
    apply(c);
  }
}

}  // namespace

BoneMap auto_map_bones(const SourceSkeleton& s, const std::string& source, int up_axis, int up_sign,
                       const SourceMotion* motion) {
  BoneMap map;
  map.fill(-1);
  std::vector<NameParts> n(s.size());
  bool has_collar = false, has_ankle = false;
  for (int j = 0; j < s.size(); ++j) {
    n[j] = split_name(s.names[j]);
    has_collar |= n[j].base == "collar" || n[j].base == "clavicle";
    has_ankle |= n[j].base == "ankle";
  }
  // candidates per canonical name; the one nearest the root wins
  auto pick = [&](const std::string& canon, Side side, std::initializer_list<const char*> bases) {
    int best = -1;
    for (const char* b : bases)
      for (int j = 0; j < s.size(); ++j)
        if (n[j].side == side && n[j].base == b && (best < 0 || depth(s, j) < depth(s, best))) best = j;
    if (best >= 0) map[bone_index(canon)] = best;
  };
  pick("Hips", kNone, {"hips", "pelvis", "hip"});
  if (map[0] < 0) {
    for (int j = 0; j < s.size(); ++j)
      if (n[j].base == "hips" || n[j].base == "pelvis") map[0] = j;
  }
  pick("Head", kNone, {"head"});
  for (auto [side, pre] : {std::pair{kLeft, "Left"}, std::pair{kRight, "Right"}}) {
    std::string P = pre;
    if (has_collar) {
      pick(P + "Shoulder", side, {"collar", "clavicle"});
      pick(P + "UpperArm", side, {"upperarm", "shoulder", "arm", "humerus"});
    } else {
      pick(P + "Shoulder", side, {"shoulder"});
      pick(P + "UpperArm", side, {"upperarm", "arm", "humerus"});
    }
    pick(P + "LowerArm", side, {"lowerarm", "forearm", "elbow"});
    pick(P + "Hand", side, {"hand", "wrist"});
    pick(P + "UpperLeg", side, {"upperleg", "upleg", "thigh", "hip", "femur"});
    pick(P + "LowerLeg", side, {"lowerleg", "knee", "calf", "shin", "leg"});
    if (has_ankle) {
      pick(P + "Foot", side, {"ankle"});
      pick(P + "Toes", side, {"foot", "toes", "toe", "toebase", "ball"});
    } else {
      pick(P + "Foot", side, {"foot"});
      pick(P + "Toes", side, {"toes", "toe", "toebase", "ball", "toe0"});
    }
    // fingers: the first three joints of each finger chain, in hierarchy order
    for (int f = 0; f < 5; ++f) {
      std::string fname = lower(kFingers[f]);
      std::vector<int> chain;
      for (int j = 0; j < s.size(); ++j) {
        const std::string& b = n[j].base;
        if (n[j].side != side || ends(b, "end") || ends(b, "tip") || ends(b, "nub")) continue;
        bool match = starts(b, fname) || (f == 4 && (starts(b, "pinky") || starts(b, "pinkie")));
        if (match) chain.push_back(j);
      }
      std::sort(chain.begin(), chain.end(), [&](int a, int b) { return depth(s, a) < depth(s, b); });
      if (chain.size() >= 3)
        for (int g = 0; g < 3; ++g) map[bone_index(P + kFingers[f] + kSegments[g])] = chain[g];
    }
  }
  // Neck: the first neck-named joint above the head; spine: the joints between Hips and it.
  int head = map[bone_index("Head")];
  if (head >= 0 && map[0] >= 0) {
    std::vector<int> path;  // from just below the head down to just above the hips
    for (int p = s.parents[head]; p >= 0 && p != map[0]; p = s.parents[p]) path.push_back(p);
    std::reverse(path.begin(), path.end());  // hips side first
    int neck_at = -1;
    for (size_t i = 0; i < path.size(); ++i)
      if (n[path[i]].base.find("neck") != std::string::npos) {
        neck_at = static_cast<int>(i);
        break;
      }
    if (neck_at >= 0) map[bone_index("Neck")] = path[neck_at];
    std::vector<int> spine(path.begin(), neck_at >= 0 ? path.begin() + neck_at : path.end());
    // joints of the spine path that carry the arms must not be skipped past
    if (spine.size() == 1) {
      map[bone_index("Spine")] = spine[0];
    } else if (spine.size() == 2) {
      map[bone_index("Spine")] = spine[0], map[bone_index("Chest")] = spine[1];
    } else if (spine.size() >= 3) {
      map[bone_index("Spine")] = spine[0];
      map[bone_index("Chest")] = spine[spine.size() - 2];
      map[bone_index("UpperChest")] = spine.back();
    }
  }
  static const char* const kRequired[] = {"Hips", "Spine", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand",
                                          "RightUpperArm", "RightLowerArm", "RightHand"};
  auto missing = [&] {
    std::string list;
    for (const char* r : kRequired)
      if (map[bone_index(r)] < 0) list += (list.empty() ? "" : ", ") + std::string(r);
    return list;
  };
  if (!missing().empty()) {
    // The names do not cover the rig: the hierarchy and rest pose fill what they left out (a
    // joint the names mapped keeps its bone).
    const BoneMap shape = map_bones_by_structure(s, motion, up_axis, up_sign);
    std::vector<bool> used(s.size(), false);
    for (int j : map)
      if (j >= 0) used[j] = true;
    for (int c = 0; c < kCanonicalBones; ++c)
      if (map[c] < 0 && shape[c] >= 0 && !used[shape[c]]) map[c] = shape[c], used[shape[c]] = true;
    if (const std::string list = missing(); !list.empty())
      throw InputError(source, "cannot map the skeleton to the canonical humanoid, by joint names or by the shape of "
                               "its hierarchy: no joint found for " + list);
  }
  for (int c = 1; c < kCanonicalBones; ++c)
    if (map[c] >= 0 && !is_ancestor(s, map[0], map[c])) map[c] = -1;  // outside the Hips' hierarchy
  return map;
}

MotionClip to_canonical(const SourceSkeleton& s, const SourceMotion& m, const BoneMap& map, const ConvertOptions& opt,
                        const std::string& source) {
  const Skeleton& k = canonical_skeleton();
  if (map[0] < 0) throw InputError(source, "no joint maps to Hips");
  Plan plan = make_plan(s, map, opt, source);
  MotionClip clip;
  clip.fps = m.fps;
  clip.resize(m.frames);
  clip.meta.file = source;
  // parts: present when their key bones are mapped
  auto has = [&](std::initializer_list<const char*> names) {
    for (const char* nme : names)
      if (map[bone_index(nme)] < 0) return false;
    return true;
  };
  clip.parts.fill(false);
  clip.parts[static_cast<int>(Part::Root)] = true;
  clip.parts[static_cast<int>(Part::Head)] = has({"Head"});
  clip.parts[static_cast<int>(Part::Spine)] = has({"Spine"});
  clip.parts[static_cast<int>(Part::LeftArm)] = has({"LeftUpperArm", "LeftLowerArm", "LeftHand"});
  clip.parts[static_cast<int>(Part::RightArm)] = has({"RightUpperArm", "RightLowerArm", "RightHand"});
  clip.parts[static_cast<int>(Part::LeftLeg)] = has({"LeftUpperLeg", "LeftLowerLeg", "LeftFoot"});
  clip.parts[static_cast<int>(Part::RightLeg)] = has({"RightUpperLeg", "RightLowerLeg", "RightFoot"});
  for (auto [part, side] : {std::pair{Part::LeftHand, "Left"}, std::pair{Part::RightHand, "Right"}}) {
    bool all = true;
    for (int b : k.bones_of(part)) all &= map[b] >= 0;
    clip.parts[static_cast<int>(part)] = all;
  }
  std::vector<glm::dquat> G, Gc(kCanonicalBones);
  std::vector<glm::dvec3> P;
  for (int t = 0; t < m.frames; ++t) {
    source_fk(s, m, t, G, P);
    for (int c = 0; c < kCanonicalBones; ++c) {
      int d = plan.driver[c];
      if (d < 0) {
        Gc[c] = c == 0 ? glm::dquat(1, 0, 0, 0) : Gc[k.bones[c].parent];
        continue;
      }
      Gc[c] = plan.F * G[d] * glm::inverse(plan.ref[d]);
      if (plan.target[c] >= 0) {
        // Swing onto the source chord (start to end joint) so directions match exactly even
        // where the source has more joints along the segment; the twist stays the driver's.
        glm::dvec3 want = plan.F * (P[plan.target[c]] - P[map[c]]);
        glm::dvec3 have = Gc[c] * plan.u_c[c];
        if (glm::length(want) > 1e-12 && glm::length(have) > 1e-12)
          Gc[c] = glm::rotation(glm::normalize(have), glm::normalize(want)) * Gc[c];
      }
    }
    clip.root_positions[t] = glm::vec3(plan.F * P[map[0]] * plan.scale);
    for (int c = 0; c < kCanonicalBones; ++c) {
      glm::dquat l = c == 0 ? Gc[0] : glm::inverse(Gc[k.bones[c].parent]) * Gc[c];
      clip.rot(t, c) = glm::quat(glm::normalize(l));
    }
  }
  if (opt.snap_twists) align_twists(clip, plan);
  return clip;
}

DirectionCheck check_directions(const SourceSkeleton& s, const SourceMotion& m, const BoneMap& map,
                                const MotionClip& clip, const ConvertOptions& opt) {
  const Skeleton& k = canonical_skeleton();
  Plan plan = make_plan(s, map, opt, "check");
  DirectionCheck out;
  double sum = 0;
  std::vector<glm::dquat> G;
  std::vector<glm::dvec3> P;
  for (int t = 0; t < m.frames; ++t) {
    source_fk(s, m, t, G, P);
    Pose pose = clip.pose(t);
    auto g = forward_kinematics(pose);
    for (int c = 1; c < kCanonicalBones; ++c) {
      if (plan.target[c] < 0) continue;
      int pc = primary_child(c);
      while (pc >= 0 && map[pc] < 0) pc = primary_child(pc);
      glm::dvec3 dc = glm::dvec3(g[pc].position - g[c].position);
      glm::dvec3 ds = plan.F * (P[plan.target[c]] - P[map[c]]);
      if (glm::length(dc) < 1e-9 || glm::length(ds) < 1e-9) continue;
      double cosang = glm::clamp(glm::dot(glm::normalize(dc), glm::normalize(ds)), -1.0, 1.0);
      double deg = glm::degrees(std::acos(cosang));
      sum += deg;
      ++out.segments;
      if (deg > out.max_degrees) out.max_degrees = deg, out.worst_bone = k.bones[c].name;
    }
  }
  out.mean_degrees = out.segments ? sum / out.segments : 0.0;
  return out;
}

}  // namespace motus
