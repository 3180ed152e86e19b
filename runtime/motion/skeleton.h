// The canonical humanoid every part of motus speaks: Unity HumanBodyBones / VRM humanoid bone
// names, parent-before-child order, T-pose rest with identity local rotations, metres, Y up,
// facing +Z (right-handed: the character's left is +X). The single definition is
// assets/skeleton/canonical.json; it is embedded into the library at build time so an installed
// binary needs no data files, and Python reads the same file (motus_train.skeleton).
#pragma once
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

namespace motus {

// LMM's ten body parts (Large Motion Model, sec. 3.3), in the paper's order. A clip marks which
// parts it carries; the representation keeps each part's columns contiguous.
enum class Part : int { Root, Face, Head, Spine, LeftArm, RightArm, LeftLeg, RightLeg, LeftHand, RightHand };
constexpr int kPartCount = 10;
using PartMask = std::array<bool, kPartCount>;
constexpr PartMask kAllParts = {true, true, true, true, true, true, true, true, true, true};

std::string_view part_name(Part p);              // "root", "face", ..., "right_hand"
std::optional<Part> part_from_name(std::string_view name);

struct Bone {
  std::string name;
  int parent = -1;                 // index into Skeleton::bones, -1 for the root
  glm::vec3 offset{0.0f};          // rest position relative to the parent (root: in the world), metres
  Part part = Part::Root;
  std::optional<glm::vec3> tip;    // leaf bones: where the bone ends (BVH End Site, rendering)
};

struct Skeleton {
  std::string name;
  int version = 0;
  std::vector<Bone> bones;         // parents always come before their children

  int size() const { return static_cast<int>(bones.size()); }
  int find(std::string_view bone_name) const;  // -1 when absent
  std::vector<int> parents() const;
  std::vector<int> children(int bone) const;
  std::vector<int> bones_of(Part part) const;  // in skeleton order
};

// The canonical skeleton has this many bones (22 body + 30 finger, as SMPL-X's body and hands);
// the loader checks the JSON against it so compile-time layouts (representation.h) stay valid.
constexpr int kCanonicalBones = 52;

const Skeleton& canonical_skeleton();
int bone_index(std::string_view name);           // canonical bone index, -1 when absent

// Parses a skeleton document (the canonical.json schema); throws InputError naming `source`.
Skeleton parse_skeleton_json(std::string_view text, const std::string& source);
// The embedded canonical.json text (what canonical_skeleton() parsed).
std::string_view canonical_skeleton_json();

}  // namespace motus
