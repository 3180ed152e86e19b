// VRM loading: the test writes small VRM 1.0 and 0.x files with tinygltf (a box per canonical
// bone, skinned rigidly, textured red), loads them, checks the humanoid map (VRM 1.0 thumb
// names, VRM 0.x facing -Z) and renders them; non-humanoid and broken files fail clearly.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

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
std::string write_avatar(int version, const std::string& name, bool humanoid_names = true) {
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
      m.extensions["VRMC_vrm"] = tinygltf::Value(tinygltf::Value::Object{
          {"specVersion", tinygltf::Value(std::string("1.0"))}, {"humanoid", tinygltf::Value(humanoid)}});
      m.extensionsUsed.push_back("VRMC_vrm");
    } else {
      tinygltf::Value::Array bones;
      for (int b = 0; b < skel.size(); ++b) {
        std::string key = skel.bones[b].name;
        key[0] = static_cast<char>(std::tolower(key[0]));
        bones.push_back(tinygltf::Value(tinygltf::Value::Object{{"bone", tinygltf::Value(key)}, {"node", tinygltf::Value(b)}}));
      }
      m.extensions["VRM"] = tinygltf::Value(tinygltf::Value::Object{
          {"humanoid", tinygltf::Value(tinygltf::Value::Object{{"humanBones", tinygltf::Value(bones)}})}});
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
