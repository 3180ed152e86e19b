#include "runtime/motion/skeleton_structure.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <glm/geometric.hpp>

#include "runtime/motion/skeleton.h"

namespace motus {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The canonical skeleton's rest proportions the chains are compared with.
struct Canon {
  double arm_ratio, leg_ratio;  // upper arm / forearm, thigh / shin
  double arm_span, leg_span;    // upper arm + forearm and thigh + shin, over the body's height
  double arm_start, leg_start;  // UpperChest -> UpperArm and Hips -> UpperLeg, over the height
  double neck_at;               // height above the chest joint, over chest -> top of the head
  Canon() {
    const Skeleton& k = canonical_skeleton();
    std::vector<glm::dvec3> p(k.size());
    for (int b = 0; b < k.size(); ++b)
      p[b] = glm::dvec3(k.bones[b].offset) + (k.bones[b].parent >= 0 ? p[k.bones[b].parent] : glm::dvec3(0));
    auto at = [&](const char* n) { return p[bone_index(n)]; };
    auto d = [&](const char* a, const char* b) { return glm::length(at(a) - at(b)); };
    arm_ratio = d("LeftUpperArm", "LeftLowerArm") / d("LeftLowerArm", "LeftHand");
    leg_ratio = d("LeftUpperLeg", "LeftLowerLeg") / d("LeftLowerLeg", "LeftFoot");
    const int head = bone_index("Head");
    const double top = at("Head").y + (k.bones[head].tip ? k.bones[head].tip->y : 0.2);
    const double floor = std::min(at("LeftToes").y, at("LeftFoot").y) - 0.05;
    const double tall = top - floor;
    arm_span = (d("LeftUpperArm", "LeftLowerArm") + d("LeftLowerArm", "LeftHand")) / tall;
    leg_span = (d("LeftUpperLeg", "LeftLowerLeg") + d("LeftLowerLeg", "LeftFoot")) / tall;
    arm_start = d("UpperChest", "LeftUpperArm") / tall;
    leg_start = d("Hips", "LeftUpperLeg") / tall;
    const double chest = at("UpperChest").y;
    neck_at = (at("Neck").y - chest) / (top - chest);
  }
};

struct Shape {
  const SourceSkeleton& s;
  glm::dvec3 up;
  std::vector<glm::dvec3> world;           // rest position of each joint
  std::vector<std::vector<int>> children;
  std::vector<glm::dvec3> end;             // where a chain through the joint ends: its End Site, else itself

  // The rest offsets with every rotation at zero, or (`motion` non-null) the pose of its first
  // frame: rigs such as Bandai's keep the body's shape in the rotations, not the offsets.
  // Parents come before children (every importer orders joints so).
  Shape(const SourceSkeleton& sk, glm::dvec3 u, const SourceMotion* motion)
      : s(sk), up(u), world(sk.size()), children(sk.size()), end(sk.size()) {
    std::vector<glm::dquat> rot(sk.size(), glm::dquat(1, 0, 0, 0));
    for (int j = 0; j < sk.size(); ++j) {
      const int p = sk.parents[j] < j ? sk.parents[j] : -1;
      const glm::dvec3 off = motion ? motion->translation[j] : sk.offsets[j];
      const glm::dquat local = motion ? motion->local[j] : glm::dquat(1, 0, 0, 0);
      rot[j] = p >= 0 ? rot[p] * local : local;
      world[j] = p >= 0 ? world[p] + rot[p] * off : off;
      if (p >= 0) children[p].push_back(j);
    }
    for (int j = 0; j < sk.size(); ++j)
      end[j] = j < static_cast<int>(sk.end_sites.size()) && sk.end_sites[j] ? world[j] + rot[j] * *sk.end_sites[j] : world[j];
    measure();
  }
  std::vector<int> size;      // joints in the subtree, itself included
  std::vector<double> reach;  // length of the longest chain down from the joint (to an End Site)
  std::vector<int> next;      // the child that chain goes through (-1 at a leaf)
  int tip(int j) const {
    while (next[j] >= 0) j = next[j];
    return j;
  }
  void measure() {
    const int n = s.size();
    size.assign(n, 1);
    reach.assign(n, 0.0);
    next.assign(n, -1);
    for (int j = n - 1; j >= 0; --j) {  // children after parents: walk backwards
      reach[j] = std::max(reach[j], glm::length(end[j] - world[j]));
      const int p = s.parents[j] < j ? s.parents[j] : -1;
      if (p < 0) continue;
      size[p] += size[j];
      const double r = glm::length(world[j] - world[p]) + reach[j];
      if (next[p] < 0 || r > reach[p]) reach[p] = r, next[p] = j;
    }
  }
  double height(const glm::dvec3& p) const { return glm::dot(p, up); }
  glm::dvec3 flat(const glm::dvec3& v) const { return v - glm::dot(v, up) * up; }
  bool leaf(int j) const { return children[j].empty(); }
  std::vector<int> path_from_root(int j) const {
    std::vector<int> p;
    for (int x = j; x >= 0; x = s.parents[x]) p.push_back(x);
    std::reverse(p.begin(), p.end());
    return p;
  }
  // The joints strictly below `from` down to `to` (to included); empty when `from` is not above it.
  std::vector<int> chain(int from, int to) const {
    std::vector<int> p;
    for (int x = to; x >= 0 && x != from; x = s.parents[x]) p.push_back(x);
    if (p.empty() || s.parents[p.back()] != from) return {};
    std::reverse(p.begin(), p.end());
    return p;
  }
  int common_ancestor(int a, int b) const {
    const std::vector<int> pa = path_from_root(a), pb = path_from_root(b);
    int c = -1;
    for (size_t i = 0; i < pa.size() && i < pb.size() && pa[i] == pb[i]; ++i) c = pa[i];
    return c;
  }
};

// Of a limb's chain [first .. hand/foot) the upper and lower joints whose segment lengths best
// match the canonical ratio, with the limb's length and its start's distance from where it leaves
// the trunk (`base`: a clavicle or hip joint at the trunk is not the limb's start) of the
// expected sizes; -1s when none fits.
struct LimbShape {
  double ratio, length, start;  // upper/lower, (upper + lower) and base-to-start distance, in the rig's units
};
std::pair<int, int> pick_hinge(const Shape& sh, const std::vector<int>& before, int end_joint, int base, const LimbShape& want,
                               double tall) {
  std::pair<int, int> best{-1, -1};
  double best_score = kInf;
  for (size_t u = 0; u < before.size(); ++u)
    for (size_t l = u + 1; l < before.size(); ++l) {
      const double a = glm::length(sh.world[before[l]] - sh.world[before[u]]);
      const double b = glm::length(sh.world[end_joint] - sh.world[before[l]]);
      if (a < 1e-9 || b < 1e-9) continue;
      const double start = glm::length(sh.world[before[u]] - sh.world[base]) + 0.02 * tall;
      const double score = std::abs(std::log(a / b / want.ratio)) + 0.5 * std::abs(std::log((a + b) / want.length)) +
                           0.5 * std::abs(std::log(start / (want.start + 0.02 * tall)));
      if (score < best_score) best_score = score, best = {before[u], before[l]};
    }
  return best;
}

}  // namespace

namespace {

BoneMap map_shape(const Shape& sh, int up_axis) {
  const SourceSkeleton& s = sh.s;
  const glm::dvec3 up = sh.up;
  BoneMap map;
  map.fill(-1);
  static const Canon canon;

  std::vector<int> leaves;
  for (int j = 0; j < s.size(); ++j)
    if (sh.leaf(j)) leaves.push_back(j);
  double lo = kInf, hi = -kInf;
  for (int j = 0; j < s.size(); ++j) lo = std::min(lo, sh.height(sh.end[j])), hi = std::max(hi, sh.height(sh.end[j]));
  const double tall = hi - lo;
  if (!(tall > 0)) return map;

  // Feet: the lowest leaf, and the lowest whose chain parts from it in the upper half of the leg
  // (a toe and a heel of one foot meet at the ankle).
  auto by_height = leaves;
  std::sort(by_height.begin(), by_height.end(), [&](int a, int b) { return sh.height(sh.end[a]) < sh.height(sh.end[b]); });
  const int foot_a = by_height.front();
  int foot_b = -1;
  for (int j : by_height) {
    const int c = sh.common_ancestor(foot_a, j);
    if (j != foot_a && c >= 0 && sh.height(sh.world[c]) - lo > 0.3 * tall) {
      foot_b = j;
      break;
    }
  }
  if (foot_b < 0) return map;
  // The hips: where the legs split, or above it the first joint that also carries the upper body
  // (a rig may hang both legs under a pelvis joint beside the spine).
  const int split = sh.common_ancestor(foot_a, foot_b);
  if (split < 0) return map;
  auto upper_branch = [&](int j) {  // the largest child of j not toward the feet; -1 if none of 5+
    int best = -1;
    for (int c : sh.children[j]) {
      if (c == sh.common_ancestor(c, foot_a) || c == sh.common_ancestor(c, foot_b)) continue;  // toward a foot
      if (sh.size[c] >= 5 && (best < 0 || sh.size[c] > sh.size[best])) best = c;
    }
    return best;
  };
  int hips = split;
  while (hips >= 0 && upper_branch(hips) < 0) hips = s.parents[hips];
  if (hips < 0) return map;
  // The chest: up the upper body to the first joint with two long branches (the arms); the
  // arms are its two longest branches, the neck and head the branch that continues the spine's
  // direction. Lengths are the rig's own, so any pose of it gives the same answer.
  int chest = upper_branch(hips);
  std::vector<int> spine{chest};
  auto long_branches = [&](int j) {
    int n = 0;
    for (int c : sh.children[j]) n += sh.size[c] >= 3;
    return n;
  };
  while (long_branches(chest) < 2) {
    if (sh.children[chest].empty()) return map;
    chest = *std::max_element(sh.children[chest].begin(), sh.children[chest].end(),
                              [&](int a, int b) { return sh.size[a] < sh.size[b]; });
    spine.push_back(chest);
  }
  std::vector<int> branches = sh.children[chest];
  std::sort(branches.begin(), branches.end(), [&](int a, int b) { return sh.reach[a] > sh.reach[b]; });
  if (branches.size() < 2) return map;
  const int hand_a = sh.tip(branches[0]), hand_b = sh.tip(branches[1]);
  const glm::dvec3 spine_dir = glm::normalize(sh.world[chest] - sh.world[hips] + 1e-9 * up);
  int head_branch = -1;
  for (size_t k = 2; k < branches.size(); ++k) {
    const glm::dvec3 d = sh.end[sh.tip(branches[k])] - sh.world[chest];
    if (glm::length(d) > 0 && glm::dot(glm::normalize(d), spine_dir) > 0.5 &&
        (head_branch < 0 || glm::dot(glm::normalize(d), spine_dir) >
                                glm::dot(glm::normalize(sh.end[sh.tip(head_branch)] - sh.world[chest]), spine_dir)))
      head_branch = branches[k];
  }
  const int top = head_branch >= 0 ? sh.tip(head_branch) : chest;

  // Facing from the feet (toes point forward); else the convention of the up axis. Sides from
  // where each limb leaves the trunk (its second joint: the first may sit on the trunk).
  glm::dvec3 forward(0.0);
  for (int f : {foot_a, foot_b}) {
    const std::vector<int> leg = sh.chain(hips, f);
    if (leg.size() >= 2) forward += sh.flat(sh.end[f] - sh.world[leg[leg.size() - 2]]);
  }
  if (glm::length(forward) < 0.02 * tall)
    forward = up_axis == 2 ? glm::dvec3(0, -1, 0) : glm::dvec3(0, 0, 1);
  forward = glm::normalize(sh.flat(forward));
  const glm::dvec3 left = glm::cross(up, forward);
  auto side_of = [&](int base, int tip) {
    const std::vector<int> c = sh.chain(base, tip);
    if (c.empty()) return 0.0;
    return glm::dot(sh.world[c[std::min<size_t>(1, c.size() - 1)]] - sh.world[base], left);
  };
  auto is_left = [&](int tip) { return side_of(tip == foot_a || tip == foot_b ? split : chest, tip) > 0; };
  if (is_left(hand_a) == is_left(hand_b)) return map;  // no left and right to tell

  const std::vector<int> neck = head_branch >= 0 ? sh.chain(chest, top) : std::vector<int>{};
  map[bone_index("Hips")] = hips;
  if (spine.size() == 1) {
    map[bone_index("Spine")] = spine[0];
  } else if (spine.size() == 2) {
    map[bone_index("Spine")] = spine[0], map[bone_index("Chest")] = spine[1];
  } else {
    map[bone_index("Spine")] = spine[0];
    map[bone_index("Chest")] = spine[spine.size() - 2];
    map[bone_index("UpperChest")] = spine.back();
  }
  if (!neck.empty()) {
    // Along the chain from the chest (distances, not heights: the pose may bend the neck).
    const glm::dvec3 from = sh.world[chest];
    const double span = glm::length(sh.end[top] - from);
    auto nearest = [&](double frac, size_t first, size_t last) {
      size_t best = first;
      for (size_t i = first; i < last; ++i)
        if (std::abs(glm::length(sh.world[neck[i]] - from) / span - frac) <
            std::abs(glm::length(sh.world[neck[best]] - from) / span - frac))
          best = i;
      return best;
    };
    // The head: where the chain branches (eyes, jaw); else its last joint, unless that is a
    // marker at the crown, hung a longer span above the joint before it than the neck's.
    size_t head_i = neck.size() - 1;
    for (size_t i = 0; i + 1 < neck.size(); ++i)
      if (sh.children[neck[i]].size() >= 2) {
        head_i = i;
        break;
      }
    const bool ends_at_joint = glm::length(sh.end[top] - sh.world[top]) < 0.01 * tall;  // Bandai: no End Site offset
    if (head_i == neck.size() - 1 && neck.size() >= 3 && !ends_at_joint) {
      const size_t k = neck.size() - 1;
      const double last = glm::length(sh.world[neck[k]] - sh.world[neck[k - 1]]);
      const double before = glm::length(sh.world[neck[k - 1]] - sh.world[neck[k - 2]]);
      if (last > 1.2 * before) head_i = k - 1;
    }
    map[bone_index("Head")] = neck[head_i];
    if (head_i > 0 && span > 0) map[bone_index("Neck")] = neck[nearest(canon.neck_at, 0, head_i)];
  }

  // Arms: shoulder (what is left before the upper arm), upper arm and forearm by proportion,
  // the hand where the fingers branch (else the end of the chain).
  for (int tip : {hand_a, hand_b}) {
    const std::string side = is_left(tip) ? "Left" : "Right";
    const int trunk = sh.common_ancestor(tip, top);
    const std::vector<int> arm = sh.chain(trunk, tip);
    if (arm.size() < 3) continue;
    size_t hand_i = arm.size() - 1;
    for (size_t i = 2; i < arm.size(); ++i)
      if (sh.children[arm[i]].size() >= 2) {
        hand_i = i;
        break;
      }
    const std::vector<int> before(arm.begin(), arm.begin() + hand_i);
    const auto [upper, lower] =
        pick_hinge(sh, before, arm[hand_i], trunk, {canon.arm_ratio, canon.arm_span * tall, canon.arm_start * tall}, tall);
    if (upper < 0) continue;
    map[bone_index(side + "UpperArm")] = upper;
    map[bone_index(side + "LowerArm")] = lower;
    map[bone_index(side + "Hand")] = arm[hand_i];
    const auto u = std::find(arm.begin(), arm.end(), upper);
    if (u != arm.begin()) map[bone_index(side + "Shoulder")] = *(u - 1);
    // Fingers: five chains of three or more joints out of the hand; the thumb is the one farthest
    // forward, the others ordered front to back (index to little).
    const int hand = arm[hand_i];
    std::vector<std::vector<int>> fingers;
    for (int c : sh.children[hand]) {
      std::vector<int> f{c};
      while (!sh.leaf(f.back())) {
        const auto& ch = sh.children[f.back()];
        f.push_back(*std::max_element(ch.begin(), ch.end(), [&](int a, int b) {
          return glm::length(sh.end[a] - sh.world[hand]) < glm::length(sh.end[b] - sh.world[hand]);
        }));
      }
      if (f.size() >= 3) fingers.push_back(f);
    }
    if (fingers.size() == 5) {
      auto ahead = [&](const std::vector<int>& f) { return glm::dot(sh.world[f[0]] - sh.world[hand], forward); };
      std::sort(fingers.begin(), fingers.end(), [&](const auto& a, const auto& b) { return ahead(a) > ahead(b); });
      // The thumb sits lowest and most forward; of the first two front-most chains, the lower.
      if (sh.height(sh.world[fingers[1][0]]) < sh.height(sh.world[fingers[0][0]])) std::swap(fingers[0], fingers[1]);
      const char* names[] = {"Thumb", "Index", "Middle", "Ring", "Little"};
      for (int k = 0; k < 5; ++k) {
        const std::vector<int>& f = fingers[k];
        const size_t skip = k > 0 && f.size() >= 4 ? 1 : 0;  // a metacarpal before the three phalanges
        for (int g = 0; g < 3 && skip + g < f.size(); ++g)
          map[bone_index(side + names[k] + (g == 0 ? "Proximal" : g == 1 ? "Intermediate" : "Distal"))] =
              f[skip + g];
      }
    }
  }

  // Legs: from where the two leg chains part; the foot where the chain turns forward (the toes
  // after it), thigh and shin by proportion.
  for (int tip : is_left(foot_a) != is_left(foot_b) ? std::vector<int>{foot_a, foot_b} : std::vector<int>{}) {
    const std::string side = is_left(tip) ? "Left" : "Right";
    std::vector<int> leg = sh.chain(hips, tip);
    const std::vector<int> other = sh.chain(hips, tip == foot_a ? foot_b : foot_a);
    size_t shared = 0;
    while (shared < leg.size() && shared < other.size() && leg[shared] == other[shared]) ++shared;
    leg.erase(leg.begin(), leg.begin() + shared);
    if (leg.size() < 3) continue;
    size_t foot_i = leg.size() - 1;
    for (size_t i = 2; i < leg.size(); ++i) {
      const glm::dvec3 next = (i + 1 < leg.size() ? sh.world[leg[i + 1]] : sh.end[leg[i]]) - sh.world[leg[i]];
      if (glm::length(sh.flat(next)) > std::abs(glm::dot(next, up)) && glm::length(next) > 0.01 * tall) {
        foot_i = i;
        break;
      }
    }
    const std::vector<int> before(leg.begin(), leg.begin() + foot_i);
    const auto [upper, lower] =
        pick_hinge(sh, before, leg[foot_i], hips, {canon.leg_ratio, canon.leg_span * tall, canon.leg_start * tall}, tall);
    if (upper < 0) continue;
    map[bone_index(side + "UpperLeg")] = upper;
    map[bone_index(side + "LowerLeg")] = lower;
    map[bone_index(side + "Foot")] = leg[foot_i];
    if (foot_i + 1 < leg.size()) map[bone_index(side + "Toes")] = leg[foot_i + 1];
  }
  return map;
}

bool complete(const BoneMap& m) {
  for (const char* r : {"Hips", "Spine", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand", "RightUpperArm",
                        "RightLowerArm", "RightHand"})
    if (m[bone_index(r)] < 0) return false;
  return true;
}

}  // namespace

BoneMap map_bones_by_structure(const SourceSkeleton& s, const SourceMotion* motion, int up_axis, int up_sign) {
  BoneMap none;
  none.fill(-1);
  if (s.size() < 10 || s.parents.size() != s.names.size() || s.offsets.size() != s.names.size()) return none;
  glm::dvec3 up(0.0);
  up[std::clamp(up_axis, 0, 2)] = up_sign < 0 ? -1.0 : 1.0;
  BoneMap rest = map_shape(Shape(s, up, nullptr), up_axis);
  if (complete(rest) || !motion || motion->frames < 1 || motion->local.size() < static_cast<size_t>(s.size()) ||
      motion->translation.size() < static_cast<size_t>(s.size()))
    return rest;
  BoneMap posed = map_shape(Shape(s, up, motion), up_axis);
  return complete(posed) ? posed : rest;
}

}  // namespace motus
