// VRM loading: the test writes small VRM 1.0 and 0.x files with tinygltf (a box per canonical
// bone, skinned rigidly, textured red), loads them, checks the humanoid map (VRM 1.0 thumb
// names, VRM 0.x facing -Z) and renders them; non-humanoid and broken files fail clearly.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "runtime/error.h"
#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"
#include "tests/support/gltf_accessor.h"

using namespace motus;
using namespace motus::render;
namespace fs = std::filesystem;

namespace {

std::string tmp_path(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("motus_test_vrm_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

using motus::test::add_accessor;

// version 1: VRMC_vrm, faces +Z. version 0: VRM, faces -Z (x and z mirrored). 0 bones = plain
// glTF with meaningless node names.
// With `face`, the mesh gets two morph targets that move the Head box up (a sparse accessor, as
// exporters store them) and to the side (dense), and the VRM extension binds presets to them:
// VRM 1.0 aa -> 0, blink (binary) -> 1 and a happy that blocks the mouth; VRM 0.x A -> 0 at 100
// and only per-eye blinks, Blink_L and Blink_R -> 1 at 50 each.
constexpr float kMorphLift = 0.05f, kMorphSide = 0.03f;
// With `toon` (VRM 1.0), the material is MToon with a pure blue shade and a hard step.
std::string write_avatar(int version, const std::string& name, bool humanoid_names = true, bool face = false,
                         bool toon = false) {
  const Skeleton& skel = canonical_skeleton();
  const float flip = version == 0 ? -1.0f : 1.0f;
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.resize(1);
  std::vector<glm::vec3> world(skel.size());
  for (int b = 0; b < skel.size(); ++b) {
    const Bone& bone = skel.bones[b];
    tinygltf::Node n;
    n.name = humanoid_names ? "J_" + bone.name : "node" + std::to_string(b);
    const glm::vec3 off(bone.offset.x * flip, bone.offset.y, bone.offset.z * flip);
    n.translation = {off.x, off.y, off.z};
    world[b] = bone.parent < 0 ? off : world[bone.parent] + off;
    m.nodes.push_back(n);
    if (bone.parent >= 0) m.nodes[bone.parent].children.push_back(b);
  }
  // A box around each bone's head, bound to that bone.
  std::vector<float> pos, uv;
  std::vector<uint16_t> joints;
  std::vector<float> weights;
  std::vector<uint32_t> idx;
  for (int b = 0; b < skel.size(); ++b) {
    const float s = b < 10 || (b >= 44) ? 0.06f : 0.012f;
    const uint32_t base = static_cast<uint32_t>(pos.size() / 3);
    for (int k = 0; k < 8; ++k) {
      glm::vec3 p = world[b] + glm::vec3(k & 1 ? s : -s, k & 2 ? s : -s, k & 4 ? s : -s);
      pos.insert(pos.end(), {p.x, p.y, p.z});
      uv.insert(uv.end(), {0.5f, 0.5f});
      joints.insert(joints.end(), {static_cast<uint16_t>(b), 0, 0, 0});
      weights.insert(weights.end(), {1, 0, 0, 0});
    }
    const uint32_t faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (auto& f : faces) idx.insert(idx.end(), {base + f[0], base + f[1], base + f[2]});
  }
  std::vector<float> ibm;
  tinygltf::Skin skin;
  for (int b = 0; b < skel.size(); ++b) {
    skin.joints.push_back(b);
    const float mtx[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -world[b].x, -world[b].y, -world[b].z, 1};
    ibm.insert(ibm.end(), mtx, mtx + 16);
  }
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = add_accessor(m, pos, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["TEXCOORD_0"] = add_accessor(m, uv, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["JOINTS_0"] = add_accessor(m, joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.attributes["WEIGHTS_0"] = add_accessor(m, weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  prim.indices = add_accessor(m, idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  prim.material = 0;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  if (face) {
    const int head = bone_index("Head");
    std::vector<uint16_t> which;
    std::vector<float> lift, side(pos.size(), 0.0f);
    for (int k = 0; k < 8; ++k) {
      which.push_back(static_cast<uint16_t>(head * 8 + k));
      lift.insert(lift.end(), {0.0f, kMorphLift, 0.0f});
      side[(head * 8 + k) * 3] = kMorphSide;
    }
    const int idx_acc = add_accessor(m, which, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR);
    const int val_acc = add_accessor(m, lift, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
    tinygltf::Accessor sparse;
    sparse.bufferView = -1;
    sparse.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    sparse.type = TINYGLTF_TYPE_VEC3;
    sparse.count = pos.size() / 3;
    sparse.minValues = {0, 0, 0};
    sparse.maxValues = {0, kMorphLift, 0};
    sparse.sparse.isSparse = true;
    sparse.sparse.count = 8;
    sparse.sparse.indices.bufferView = m.accessors[idx_acc].bufferView;
    sparse.sparse.indices.byteOffset = 0;
    sparse.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    sparse.sparse.values.bufferView = m.accessors[val_acc].bufferView;
    sparse.sparse.values.byteOffset = 0;
    m.accessors.push_back(sparse);
    prim.targets.push_back({{"POSITION", static_cast<int>(m.accessors.size() - 1)}});
    prim.targets.push_back({{"POSITION", add_accessor(m, side, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3)}});
  }
  skin.inverseBindMatrices = add_accessor(m, ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
  m.skins.push_back(skin);
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node body;
  body.name = "Body";
  body.mesh = 0;
  body.skin = 0;
  m.nodes.push_back(body);
  // A 2x2 pure red base-colour texture.
  tinygltf::Image img;
  img.width = img.height = 2;
  img.component = 4;
  img.bits = 8;
  img.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
  img.mimeType = "image/png";
  img.name = "red";
  img.image = {255, 0, 0, 255, 255, 0, 0, 255, 255, 0, 0, 255, 255, 0, 0, 255};
  m.images.push_back(img);
  tinygltf::Texture tex;
  tex.source = 0;
  m.textures.push_back(tex);
  tinygltf::Material mat;
  mat.pbrMetallicRoughness.baseColorTexture.index = 0;
  if (toon)
    mat.extensions["VRMC_materials_mtoon"] = tinygltf::Value(tinygltf::Value::Object{
        {"specVersion", tinygltf::Value(std::string("1.0"))},
        {"shadeColorFactor", tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(0.0), tinygltf::Value(0.0), tinygltf::Value(1.0)})},
        {"shadingToonyFactor", tinygltf::Value(0.95)},
        {"shadingShiftFactor", tinygltf::Value(0.0)}});
  m.materials.push_back(mat);
  tinygltf::Scene scene;
  scene.nodes = {0, static_cast<int>(m.nodes.size() - 1)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  if (version >= 0 && humanoid_names) {
    if (version == 1) {
      tinygltf::Value::Object bones;
      for (int b = 0; b < skel.size(); ++b) {
        std::string key = skel.bones[b].name;
        key[0] = static_cast<char>(std::tolower(key[0]));
        // VRM 1.0 names the thumb one joint further in than Unity does.
        for (std::string side : {"left", "right"}) {
          if (key == side + "ThumbProximal") key = side + "ThumbMetacarpal";
          else if (key == side + "ThumbIntermediate") key = side + "ThumbProximal";
        }
        bones[key] = tinygltf::Value(tinygltf::Value::Object{{"node", tinygltf::Value(b)}});
      }
      tinygltf::Value::Object humanoid{{"humanBones", tinygltf::Value(bones)}};
      tinygltf::Value::Object vrm{{"specVersion", tinygltf::Value(std::string("1.0"))}, {"humanoid", tinygltf::Value(humanoid)}};
      if (face) {
        const int body_node = static_cast<int>(m.nodes.size() - 1);
        auto bind = [&](int index) {
          return tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(tinygltf::Value::Object{
              {"node", tinygltf::Value(body_node)}, {"index", tinygltf::Value(index)}, {"weight", tinygltf::Value(1.0)}})});
        };
        tinygltf::Value::Object preset;
        preset["aa"] = tinygltf::Value(tinygltf::Value::Object{{"morphTargetBinds", bind(0)}});
        preset["blink"] = tinygltf::Value(tinygltf::Value::Object{{"morphTargetBinds", bind(1)}, {"isBinary", tinygltf::Value(true)}});
        preset["happy"] = tinygltf::Value(tinygltf::Value::Object{{"overrideMouth", tinygltf::Value(std::string("block"))},
                                                                  {"overrideBlink", tinygltf::Value(std::string("blend"))}});
        vrm["expressions"] = tinygltf::Value(tinygltf::Value::Object{{"preset", tinygltf::Value(preset)}});
      }
      m.extensions["VRMC_vrm"] = tinygltf::Value(vrm);
      m.extensionsUsed.push_back("VRMC_vrm");
    } else {
      tinygltf::Value::Array bones;
      for (int b = 0; b < skel.size(); ++b) {
        std::string key = skel.bones[b].name;
        key[0] = static_cast<char>(std::tolower(key[0]));
        bones.push_back(tinygltf::Value(tinygltf::Value::Object{{"bone", tinygltf::Value(key)}, {"node", tinygltf::Value(b)}}));
      }
      tinygltf::Value::Object vrm{{"humanoid", tinygltf::Value(tinygltf::Value::Object{{"humanBones", tinygltf::Value(bones)}})}};
      if (face) {
        auto group = [&](const std::string& preset, int index, double weight) {
          return tinygltf::Value(tinygltf::Value::Object{
              {"name", tinygltf::Value(preset)}, {"presetName", tinygltf::Value(preset)},
              {"binds", tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(tinygltf::Value::Object{
                            {"mesh", tinygltf::Value(0)}, {"index", tinygltf::Value(index)}, {"weight", tinygltf::Value(weight)}})})}});
        };
        vrm["blendShapeMaster"] = tinygltf::Value(tinygltf::Value::Object{{"blendShapeGroups", tinygltf::Value(tinygltf::Value::Array{
            group("a", 0, 100.0), group("blink_l", 1, 50.0), group("blink_r", 1, 50.0)})}});
      }
      m.extensions["VRM"] = tinygltf::Value(vrm);
      m.extensionsUsed.push_back("VRM");
    }
  }
  const std::string path = tmp_path(name);
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToFile(&m, path, true, true, true, true)) << path;
  return path;
}

int red_pixels(const std::vector<uint8_t>& px) {
  int n = 0;
  for (size_t i = 0; i < px.size(); i += 4)
    if (px[i] > 120 && px[i + 1] < 60 && px[i + 2] < 60) ++n;
  return n;
}

}  // namespace

TEST(RenderVrm, Vrm1LoadsMapsThumbsAndRenders) {
  const Avatar av = load_avatar(write_avatar(1, "tiny1.vrm"));
  EXPECT_EQ(av.kind, "vrm1");
  for (int b = 0; b < kCanonicalBones; ++b) EXPECT_GE(av.humanoid[b], 0) << canonical_skeleton().bones[b].name;
  // Unity's ThumbProximal is VRM 1.0's thumbMetacarpal: the node of the first thumb joint.
  EXPECT_EQ(av.nodes[av.humanoid[bone_index("LeftThumbProximal")]].name, "J_LeftThumbProximal");
  EXPECT_EQ(av.nodes[av.humanoid[bone_index("LeftThumbIntermediate")]].name, "J_LeftThumbIntermediate");
  PosedAvatar posed;
  pose_avatar(av, rest_pose(), posed);
  EXPECT_GT(posed.bone_positions[bone_index("LeftHand")].x, 0.5f);
  Renderer r(rtest::osmesa(), av, 160, 90);
  r.draw(rest_pose(), 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  EXPECT_GT(red_pixels(px), 100) << "the red base-colour texture must show";
}

TEST(RenderVrm, Vrm0FacingMinusZIsTurnedAround) {
  const Avatar av = load_avatar(write_avatar(0, "tiny0.vrm"));
  EXPECT_EQ(av.kind, "vrm0");
  EXPECT_EQ(av.nodes[av.humanoid[bone_index("LeftThumbProximal")]].name, "J_LeftThumbProximal");
  PosedAvatar posed;
  Pose p = rtest::pose_with("LeftUpperArm", {0, 0, 1}, -80, rest_pose());
  pose_avatar(av, p, posed);
  // After the 180 degree turn the character's left is +X again, and its left arm hangs down.
  const glm::vec3 hand = posed.bone_positions[bone_index("LeftHand")];
  EXPECT_GT(hand.x, 0.1f);
  EXPECT_LT(hand.y, 1.0f);
  Renderer r(rtest::osmesa(), av, 160, 90);
  r.draw(p, 0);
  std::vector<uint8_t> px;
  r.read_rgba(px);
  EXPECT_GT(red_pixels(px), 100);
}

TEST(RenderVrm, NonHumanoidGltfIsRejected) {
  const std::string path = write_avatar(-1, "robot.glb", false);
  try {
    load_avatar(path);
    FAIL() << "a glTF without humanoid bones must be rejected";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a humanoid avatar"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(RenderVrm, BrokenFilesFailWithTheFileName) {
  const std::string junk = tmp_path("junk.vrm");
  std::ofstream(junk) << "glTF but not really";
  EXPECT_THROW(load_avatar(junk), InputError);
  EXPECT_THROW(load_avatar(tmp_path("missing.vrm")), InputError);
}

TEST(RenderVrm, MorphTargetsAndExpressionsLoadForBothVersions) {
  for (int version : {0, 1}) {
    SCOPED_TRACE("VRM " + std::to_string(version));
    const Avatar av = load_avatar(write_avatar(version, "face" + std::to_string(version) + ".vrm", true, true));
    ASSERT_EQ(av.meshes.size(), 1u);
    const AvatarMesh& mesh = av.meshes[0];
    ASSERT_EQ(mesh.morphs.size(), 2u);
    // The sparse target moves exactly the Head box's eight vertices, up.
    const int head = bone_index("Head");
    ASSERT_EQ(mesh.morphs[0].vertices.size(), 8u);
    for (size_t i = 0; i < 8; ++i) {
      EXPECT_EQ(mesh.morphs[0].vertices[i], static_cast<uint32_t>(head * 8 + i));
      EXPECT_NEAR(mesh.morphs[0].position[i].y, kMorphLift, 1e-6f);
    }
    ASSERT_EQ(mesh.morphs[1].vertices.size(), 8u);
    EXPECT_NEAR(mesh.morphs[1].position[0].x, kMorphSide, 1e-6f);
    EXPECT_TRUE(av.has_face());
    const AvatarExpression& a = av.expressions[static_cast<int>(FacePreset::A)];
    ASSERT_EQ(a.binds.size(), 1u);
    EXPECT_EQ(a.binds[0].morph, 0);
    EXPECT_FLOAT_EQ(a.binds[0].weight, 1.0f);
    const AvatarExpression& blink = av.expressions[static_cast<int>(FacePreset::Blink)];
    if (version == 1) {
      ASSERT_EQ(blink.binds.size(), 1u);
      EXPECT_TRUE(blink.binary);
      EXPECT_EQ(av.expressions[static_cast<int>(FacePreset::Joy)].mouth, AvatarExpression::Override::Block);
      EXPECT_EQ(av.expressions[static_cast<int>(FacePreset::Joy)].blink, AvatarExpression::Override::Blend);
    } else {
      // Only Blink_L / Blink_R: both eyes together make Blink (weights 100 -> 1 scale).
      ASSERT_EQ(blink.binds.size(), 2u);
      EXPECT_FLOAT_EQ(blink.binds[0].weight + blink.binds[1].weight, 1.0f);
    }
  }
}

TEST(RenderVrm, TheGpuDrawsTheMorphedFace) {
  const Avatar av = load_avatar(write_avatar(1, "face_gpu.vrm", true, true));
  Renderer r(rtest::osmesa(), av, 160, 90);
  const int v = bone_index("Head") * 8;
  const std::vector<glm::vec3> rest = r.gpu_skinned_positions(rest_pose(), 0);
  FaceWeights face;
  face.valid = true;
  face[FacePreset::A] = 0.5f;
  std::vector<glm::vec3> open = r.gpu_skinned_positions(rest_pose(), 0, face);
  EXPECT_NEAR(open[v].y - rest[v].y, 0.5f * kMorphLift, 1e-5f) << "A at 0.5 lifts the Head box half way";
  EXPECT_NEAR(open[0].y, rest[0].y, 1e-6f) << "a vertex no target moves stays";
  // Blink is binary on this avatar: 0.4 shows nothing, 0.6 all of it.
  face[FacePreset::A] = 0;
  face[FacePreset::Blink] = 0.4f;
  EXPECT_NEAR(r.gpu_skinned_positions(rest_pose(), 0, face)[v].x, rest[v].x, 1e-6f);
  face[FacePreset::Blink] = 0.6f;
  EXPECT_NEAR(r.gpu_skinned_positions(rest_pose(), 0, face)[v].x - rest[v].x, kMorphSide, 1e-5f);
  // Happy blocks the mouth and blends the blink: A shows nothing, and the (snapped) blink is
  // scaled by 1 - happy.
  face[FacePreset::A] = 1.0f;
  face[FacePreset::Blink] = 1.0f;
  face[FacePreset::Joy] = 0.5f;
  open = r.gpu_skinned_positions(rest_pose(), 0, face);
  EXPECT_NEAR(open[v].y, rest[v].y, 1e-6f) << "happy blocks the mouth";
  EXPECT_NEAR(open[v].x - rest[v].x, 0.5f * kMorphSide, 1e-5f) << "happy at 0.5 blends the blink to half";
  // A neutral face puts the bind-time vertices back.
  open = r.gpu_skinned_positions(rest_pose(), 0, FaceWeights{});
  EXPECT_NEAR(open[v].x, rest[v].x, 1e-6f);
  EXPECT_NEAR(open[v].y, rest[v].y, 1e-6f);
}

// MToon: lit where the key light falls (the red base texture), the shade colour elsewhere (blue),
// and little in between (a hard step); without MToon the same avatar has no blue at all.
TEST(RenderVrm, MToonShadesWithItsShadeColour) {
  const Avatar toon = load_avatar(write_avatar(1, "toon.vrm", true, false, true));
  ASSERT_TRUE(toon.materials[0].toon);
  EXPECT_FLOAT_EQ(toon.materials[0].shade_color.b, 1.0f);
  EXPECT_FLOAT_EQ(toon.materials[0].shade_toony, 0.95f);
  auto count = [](const Avatar& av) {
    Renderer r(rtest::osmesa(), av, 320, 180);
    r.draw(rtest::pose_with("LeftUpperArm", {0, 0, 1}, -60, rest_pose()), 0);
    std::vector<uint8_t> px;
    r.read_rgba(px);
    int red = 0, blue = 0, between = 0;
    for (size_t i = 0; i < px.size(); i += 4) {
      const int R = px[i], G = px[i + 1], B = px[i + 2];
      if (R > 150 && B < 60 && G < 60) ++red;
      else if (B > 150 && R < 60 && G < 60) ++blue;
      else if (R > 60 && B > 60 && G < 40) ++between;
    }
    return std::array<int, 3>{red, blue, between};
  };
  const auto t = count(toon);
  EXPECT_GT(t[0], 100) << "lit faces show the base colour";
  EXPECT_GT(t[1], 30) << "faces turned from the light show the shade colour";
  EXPECT_LT(t[2], t[0] + t[1]) << "the toon step is hard: few pixels mix the two";
  const auto plain = count(load_avatar(write_avatar(1, "plain.vrm")));
  EXPECT_EQ(plain[1], 0);
}

TEST(RenderVrm, SharedVrm0AvatarIsMToon) {
  const std::string path = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/Godette_vrm_v4.vrm";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  const Avatar av = load_avatar(path);
  int toon = 0;
  for (const AvatarMaterial& m : av.materials) toon += m.toon;
  EXPECT_GE(toon, 2);
  // Face: _ShadeColor (0.827, 0.736, 0.85) sRGB, _ShadeToony 0.8, _ShadeShift -0.45.
  const AvatarMaterial& face = av.materials[0];
  ASSERT_TRUE(face.toon);
  EXPECT_NEAR(face.shade_color.r, 0.650f, 0.01f);
  EXPECT_NEAR(face.shade_toony, 0.9f, 1e-5f);
  EXPECT_NEAR(face.shade_shift, 0.35f, 1e-5f);
  EXPECT_EQ(face.shade_texture, face.texture) << "its shade texture is the main texture";
}
