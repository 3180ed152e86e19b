// An avatar as the renderer sees it: a glTF-like node tree, skins, meshes with up to four joint
// weights per vertex and morph targets, materials with base colour (and texture), the humanoid
// map from canonical bones to nodes, and the face expressions bound to morph targets. The built-in default avatar and loaded VRM / glTF files both end
// up here, and one posing path (avatar_pose.h) drives them all.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "runtime/motion/face_weights.h"
#include "runtime/motion/skeleton.h"

namespace motus::render {

struct AvatarVertex {
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f, 1.0f, 0.0f};
  glm::vec2 uv{0.0f};
  glm::vec4 color{1.0f};               // multiplies the material's base colour (glTF COLOR_0)
  std::array<uint16_t, 4> joints{};    // indices into the mesh's skin joint list
  std::array<float, 4> weights{1, 0, 0, 0};
};

struct AvatarTexture {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // sRGB, rows top-down as glTF images are
};

struct AvatarMaterial {
  glm::vec4 base_color{1.0f};  // sRGB-encoded factor
  int texture = -1;            // index into Avatar::textures
  // MToon's shade: the colour (and texture) the lit colour falls to away from the light, with a
  // hard-edged toon step rather than a smooth falloff.
  bool toon = false;
  glm::vec3 shade_color{0.0f};  // linear
  int shade_texture = -1;       // index into Avatar::textures; -1 = the shade colour alone
  float shade_shift = 0.0f;     // moves the step: negative lights more of the surface
  float shade_toony = 0.9f;     // 1 = a hard step, 0 = a smooth ramp
  enum class Alpha { Opaque, Mask, Blend } alpha = Alpha::Opaque;
  float alpha_cutoff = 0.5f;
  bool double_sided = false;
};

// One glTF morph target of a mesh, sparse: the vertices it moves and their deltas.
struct AvatarMorph {
  std::vector<uint32_t> vertices;
  std::vector<glm::vec3> position;  // per entry of `vertices`
  std::vector<glm::vec3> normal;
};

struct AvatarPrimitive {
  uint32_t first_index = 0, index_count = 0;
  int material = 0;
};

struct AvatarMesh {
  std::vector<AvatarVertex> vertices;  // in the mesh node's space at bind time
  std::vector<uint32_t> indices;       // triangles
  std::vector<AvatarPrimitive> primitives;
  std::vector<AvatarMorph> morphs;
  int skin = -1;  // index into Avatar::skins; -1 = rigid, follows `node`
  int node = -1;
};

// A face preset as the avatar defines it (VRM 0.x blend shape group, VRM 1.0 expression): morph
// target weights it sets at full strength, and how it overrides blinking and the mouth.
struct AvatarExpression {
  struct Bind {
    int mesh = 0;   // index into Avatar::meshes
    int morph = 0;  // index into that mesh's morphs
    float weight = 1.0f;
  };
  enum class Override { None, Block, Blend };
  std::vector<Bind> binds;
  bool binary = false;  // VRM isBinary: the weight snaps to 0 or 1 at 0.5
  Override blink = Override::None, mouth = Override::None;
};

struct AvatarNode {
  std::string name;
  int parent = -1;  // parents come before children
  glm::vec3 translation{0.0f};
  glm::quat rotation{1, 0, 0, 0};
  glm::vec3 scale{1.0f};
};

struct AvatarSkin {
  std::vector<int> joints;              // node indices
  std::vector<glm::mat4> inverse_bind;  // one per joint
};

struct Avatar {
  std::string name;
  std::string kind;  // "default", "vrm0", "vrm1", "gltf"
  std::vector<AvatarNode> nodes;
  std::vector<AvatarSkin> skins;
  std::vector<AvatarMesh> meshes;
  std::vector<AvatarMaterial> materials;
  std::vector<AvatarTexture> textures;
  std::array<int, kCanonicalBones> humanoid;  // canonical bone -> node index, -1 = absent
  // Turns the file's space into motus space (Y up, facing +Z): identity for VRM 1.0,
  // 180 degrees about Y for VRM 0.x (which faces -Z).
  glm::quat orientation{1, 0, 0, 0};
  std::array<AvatarExpression, kFacePresets> expressions;  // indexed by FacePreset
  // How the eyes follow a look (VRM 0.x firstPerson.lookAtTypeName, VRM 1.0 lookAt.type): the
  // eye bones turn, or the Look* expressions show, by the file's range maps.
  enum class LookAt { None, Bone, Expression } look_at = LookAt::None;
  LookRanges look_ranges = LookRanges::bones();
  std::array<AvatarExpression, kLookDirs> look;  // indexed by LookDir
  std::array<int, 2> eye_nodes{-1, -1};          // the left and right eye bones' nodes

  Avatar() { humanoid.fill(-1); }
  size_t triangle_count() const;
  bool has_face() const;  // any expression binds a morph target
};

// The project's own avatar, generated in code (licence clean): a stylised humanoid bound to
// the canonical skeleton, with five-fingered hands and a face (eyes, nose, hair) that shows
// where the head points, whose mouth, eyelids and brows the face presets move.
Avatar make_default_avatar();

// Adds a subdivided copy of every triangle until the avatar has at least `min_triangles`
// (benchmarks: the same silhouette at a heavier cost).
Avatar densify_avatar(const Avatar& avatar, size_t min_triangles);

// Loads a VRM 0.x / 1.0 file (or a glTF / GLB whose node names match the humanoid bones).
// Throws InputError naming the file: unreadable, not glTF, no skinned mesh, or not humanoid.
Avatar load_avatar(const std::string& path);

// Empty path -> the default avatar; otherwise load_avatar.
Avatar avatar_or_default(const std::string& path);

}  // namespace motus::render
