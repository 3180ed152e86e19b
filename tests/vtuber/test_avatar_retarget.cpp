// Retargeting onto a user's VRM: the test writes a VRM 1.0 file with tinygltf (an A-pose rest,
// a longer spine, long upper arms, short forearms, no toes, under a non-humanoid "Armature"
// node), loads it with the renderer's loader, converts it for the solver and checks that the solved
// motion is what both consumers get: the renderer's posing (pose_avatar) and the VMC stream
// (decoded by liblo on loopback).
#include <gtest/gtest.h>

#include <time.h>

#include <algorithm>
#include <lo/lo.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "runtime/error.h"
#include "runtime/motion/fk.h"
#include "runtime/motion/retarget_solver.h"
#include "runtime/motion/skeleton.h"
#include "runtime/render/avatar_pose.h"
#include "runtime/render/avatar_retarget.h"
#include "runtime/vtuber/vmc_pose.h"
#include "runtime/vtuber/vmc_sink.h"
#include "tests/support/gltf_accessor.h"

#include "gesture_fixture.h"

using namespace motus;
namespace fs = std::filesystem;

namespace {

constexpr float kAPose = 40.0f;  // degrees the upper arms rest below horizontal

float proportion(const std::string& name) {
  if (name == "Spine" || name == "Chest" || name == "UpperChest") return 1.15f;
  if (name.find("LowerArm") != std::string::npos) return 1.3f;  // the upper arm's length
  if (name == "LeftHand" || name == "RightHand") return 0.75f;   // the forearm's
  if (name.find("Proximal") != std::string::npos) return 1.2f;
  return 1.0f;
}

bool in_avatar(const std::string& name) { return name.find("Toes") == std::string::npos; }

using motus::test::add_accessor;

struct WrittenAvatar {
  std::string path;
  std::map<std::string, glm::vec3> world;  // rest world position of each humanoid bone
};

// Node 0 is "Armature" (non-humanoid, offset 10 cm back); the bones follow in canonical order.
// Version 0 writes the same avatar as VRM 0.x does: facing -Z (every offset and rotation turned
// 180 degrees about Y), with the VRM 0.x humanoid table; `world` is then in the file's axes.
WrittenAvatar write_a_pose_vrm(int version = 1) {
  const Skeleton& skel = canonical_skeleton();
  const glm::quat turn = version == 0 ? glm::angleAxis(glm::pi<float>(), glm::vec3(0, 1, 0)) : glm::quat(1, 0, 0, 0);
  const glm::vec3 armature = turn * glm::vec3(0.0f, 0.0f, -0.1f);
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.resize(1);
  tinygltf::Node root;
  root.name = "Armature";
  root.translation = {armature.x, armature.y, armature.z};
  m.nodes.push_back(root);
  std::vector<int> node_of(skel.size(), -1);
  std::vector<glm::mat4> world(skel.size());
  WrittenAvatar out;
  for (int b = 0; b < skel.size(); ++b) {
    const Bone& bone = skel.bones[b];
    if (!in_avatar(bone.name)) continue;
    tinygltf::Node n;
    n.name = "J_Bip_" + bone.name;
    const glm::vec3 off = turn * (b == 0 ? glm::vec3(0, 1.05f, 0) : bone.offset * proportion(bone.name));
    n.translation = {off.x, off.y, off.z};
    glm::quat r(1, 0, 0, 0);
    if (bone.name == "LeftUpperArm") r = glm::angleAxis(glm::radians(-kAPose), glm::vec3(0, 0, 1));
    if (bone.name == "RightUpperArm") r = glm::angleAxis(glm::radians(kAPose), glm::vec3(0, 0, 1));
    r = glm::normalize(turn * r * glm::inverse(turn));
    if (std::abs(r.w) < 1.0f - 1e-7f) n.rotation = {r.x, r.y, r.z, r.w};
    const glm::mat4 local = glm::translate(glm::mat4(1.0f), off) * glm::mat4_cast(r);
    world[b] = (b == 0 ? glm::translate(glm::mat4(1.0f), armature) : world[bone.parent]) * local;
    out.world[bone.name] = glm::vec3(world[b][3]);
    node_of[b] = static_cast<int>(m.nodes.size());
    m.nodes.push_back(n);
    m.nodes[b == 0 ? 0 : node_of[bone.parent]].children.push_back(node_of[b]);
  }
  // A small box at each bone, rigidly bound to it.
  std::vector<float> pos, weights, ibm;
  std::vector<uint16_t> joints;
  std::vector<uint32_t> idx;
  tinygltf::Skin skin;
  for (int b = 0; b < skel.size(); ++b) {
    if (node_of[b] < 0) continue;
    const uint16_t j = static_cast<uint16_t>(skin.joints.size());
    skin.joints.push_back(node_of[b]);
    const glm::mat4 inv = glm::inverse(world[b]);
    ibm.insert(ibm.end(), &inv[0][0], &inv[0][0] + 16);
    const uint32_t base = static_cast<uint32_t>(pos.size() / 3);
    const glm::vec3 c = glm::vec3(world[b][3]);
    for (int k = 0; k < 8; ++k) {
      const float s = 0.015f;
      const glm::vec3 p = c + glm::vec3(k & 1 ? s : -s, k & 2 ? s : -s, k & 4 ? s : -s);
      pos.insert(pos.end(), {p.x, p.y, p.z});
      joints.insert(joints.end(), {j, 0, 0, 0});
      weights.insert(weights.end(), {1, 0, 0, 0});
    }
    const uint32_t faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (auto& f : faces) idx.insert(idx.end(), {base + f[0], base + f[1], base + f[2]});
  }
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = add_accessor(m, pos, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
  prim.attributes["JOINTS_0"] = add_accessor(m, joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4);
  prim.attributes["WEIGHTS_0"] = add_accessor(m, weights, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4);
  prim.indices = add_accessor(m, idx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR);
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  skin.inverseBindMatrices = add_accessor(m, ibm, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4);
  m.skins.push_back(skin);
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  tinygltf::Node body;
  body.name = "Body";
  body.mesh = 0;
  body.skin = 0;
  m.nodes.push_back(body);
  m.materials.emplace_back();
  m.meshes[0].primitives[0].material = 0;
  tinygltf::Scene scene;
  scene.nodes = {0, static_cast<int>(m.nodes.size() - 1)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  if (version == 1) {
    tinygltf::Value::Object bones;
    for (int b = 0; b < skel.size(); ++b) {
      if (node_of[b] < 0) continue;
      std::string key = skel.bones[b].name;
      key[0] = static_cast<char>(std::tolower(key[0]));
      for (std::string side : {"left", "right"}) {  // VRM 1.0 thumbs are one joint further in
        if (key == side + "ThumbProximal") key = side + "ThumbMetacarpal";
        else if (key == side + "ThumbIntermediate") key = side + "ThumbProximal";
      }
      bones[key] = tinygltf::Value(tinygltf::Value::Object{{"node", tinygltf::Value(node_of[b])}});
    }
    m.extensions["VRMC_vrm"] = tinygltf::Value(tinygltf::Value::Object{
        {"specVersion", tinygltf::Value(std::string("1.0"))},
        {"humanoid", tinygltf::Value(tinygltf::Value::Object{{"humanBones", tinygltf::Value(bones)}})}});
    m.extensionsUsed.push_back("VRMC_vrm");
  } else {
    tinygltf::Value::Array bones;
    for (int b = 0; b < skel.size(); ++b) {
      if (node_of[b] < 0) continue;
      std::string key = skel.bones[b].name;
      key[0] = static_cast<char>(std::tolower(key[0]));
      bones.push_back(tinygltf::Value(tinygltf::Value::Object{{"bone", tinygltf::Value(key)}, {"node", tinygltf::Value(node_of[b])}}));
    }
    m.extensions["VRM"] = tinygltf::Value(tinygltf::Value::Object{
        {"humanoid", tinygltf::Value(tinygltf::Value::Object{{"humanBones", tinygltf::Value(bones)}})}});
    m.extensionsUsed.push_back("VRM");
  }

  const fs::path dir = fs::temp_directory_path() / ("motus_test_retarget_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  out.path = (dir / ("a_pose" + std::to_string(version) + ".vrm")).string();
  tinygltf::TinyGLTF writer;
  EXPECT_TRUE(writer.WriteGltfSceneToFile(&m, out.path, true, true, true, true)) << out.path;
  return out;
}

using motus::test::gesture;

struct Loaded {
  WrittenAvatar file;
  render::Avatar avatar;
  RetargetSkeleton skel;
};

Loaded load_written(int version) {
  Loaded x;
  x.file = write_a_pose_vrm(version);
  x.avatar = render::load_avatar(x.file.path);
  x.skel = render::retarget_skeleton(x.avatar);
  return x;
}

const Loaded& loaded(int version = 1) {
  static const Loaded l1 = load_written(1), l0 = load_written(0);
  return version == 0 ? l0 : l1;
}

// Forward kinematics of a VMC frame in Unity's axes, as a receiver poses the bones it gets: world
// transforms by name (the Hips at Root/Pos + their local position).
std::map<std::string, std::pair<glm::vec3, glm::quat>> unity_world(const vtuber::VmcFrame& f,
                                                                  const std::vector<int>& parent) {
  std::map<std::string, std::pair<glm::vec3, glm::quat>> w;
  std::vector<std::pair<glm::vec3, glm::quat>> at(f.bones.size());
  for (size_t i = 0; i < f.bones.size(); ++i) {
    const auto& b = f.bones[i];
    if (parent[i] < 0) {
      at[i] = {f.root_position + b.position, b.rotation};
    } else {
      const auto& p = at[parent[i]];
      at[i] = {p.first + p.second * b.position, glm::normalize(p.second * b.rotation)};
    }
    w[std::string(b.name)] = at[i];
  }
  return w;
}

}  // namespace

TEST(VrmRetarget, SkeletonIsTheFileRestInMetres) {
  const Loaded& l = loaded();
  ASSERT_EQ(l.avatar.kind, "vrm1");
  ASSERT_EQ(l.skel.size(), kCanonicalBones - 2);  // no toes
  EXPECT_EQ(l.skel.bones[0].name, "Hips");
  EXPECT_EQ(l.skel.find("LeftToes"), -1);
  // Forward kinematics of the converted rest reproduces every bone where the file put it,
  // the non-humanoid Armature offset included.
  const auto rest = avatar_fk(l.skel, {}, nullptr);
  for (int i = 0; i < l.skel.size(); ++i) {
    const glm::vec3 want = l.file.world.at(l.skel.bones[i].name);
    EXPECT_LT(glm::length(rest[i].position - want), 1e-5f) << l.skel.bones[i].name;
  }
  // A-pose: the forearm points 40 degrees below horizontal, out to the character's left (+X).
  const glm::vec3 fore = rest[l.skel.find("LeftHand")].position - rest[l.skel.find("LeftLowerArm")].position;
  EXPECT_NEAR(glm::degrees(std::asin(-glm::normalize(fore).y)), kAPose, 0.01);
  EXPECT_GT(fore.x, 0.0f);
  EXPECT_THROW(render::retarget_skeleton(render::Avatar{}), InputError);
}

TEST(VrmRetarget, SolvedHandsFollowAndTheRendererShowsTheSolve) {
  const Loaded& l = loaded();
  Retargeter rt(l.skel);
  const int frames = 60;
  double max_err = 0, acc_a = 0, acc_c = 0, max_render_gap = 0, max_rot_gap = 0;
  std::vector<glm::vec3> hand_a, hand_c;
  const int hand = l.skel.find("LeftHand"), chest = l.skel.find("UpperChest");
  ASSERT_GE(hand, 0);
  ASSERT_GE(chest, 0);
  for (int t = 0; t < frames; ++t) {
    const Pose p = gesture(t);
    const RetargetPose sol = rt.solve(p);
    const auto g = avatar_fk(l.skel, sol.root_position, sol.local_rotations.data());
    const auto c = forward_kinematics(p);
    for (const std::string side : {"Left", "Right"}) {
      const glm::vec3 got = g[l.skel.find(side + "Hand")].position - g[chest].position;
      const glm::vec3 want = (c[bone_index(side + "Hand")].position - c[bone_index("UpperChest")].position) *
                             static_cast<float>(rt.arm_scale(side == "Left"));
      max_err = std::max(max_err, double(glm::length(got - want)));
    }
    hand_a.push_back(g[hand].position - g[chest].position);
    hand_c.push_back((c[bone_index("LeftHand")].position - c[bone_index("UpperChest")].position) *
                     static_cast<float>(rt.arm_scale(true)));
    // The renderer's posing of the canonical stand-in lands every bone where the solver put it.
    render::PosedAvatar posed;
    render::pose_avatar(l.avatar, render::canonical_pose_for(l.skel, sol), posed);
    for (int i = 0; i < l.skel.size(); ++i) {
      const int node = l.avatar.humanoid[bone_index(l.skel.bones[i].name)];
      const glm::mat4& w = posed.node_world[node];
      max_render_gap = std::max(max_render_gap, double(glm::length(glm::vec3(w[3]) - g[i].position)));
      const glm::quat r = glm::normalize(glm::quat_cast(glm::mat3(w)));
      max_rot_gap = std::max(max_rot_gap, 1.0 - std::abs(double(glm::dot(r, g[i].rotation))));
    }
  }
  for (int t = 1; t + 1 < frames; ++t) {
    acc_a = std::max(acc_a, double(glm::length(hand_a[t + 1] - 2.0f * hand_a[t] + hand_a[t - 1])));
    acc_c = std::max(acc_c, double(glm::length(hand_c[t + 1] - 2.0f * hand_c[t] + hand_c[t - 1])));
  }
  std::printf("VRM A-pose avatar: hand error %.2f cm, renderer gap %.2g m\n", max_err * 100, max_render_gap);
  EXPECT_LT(max_err, 0.02);  // hands within 2 cm of the scaled canonical hands, relative to the chest
  ASSERT_GT(acc_c, 0.0);
  EXPECT_LT(acc_a, 1.5 * acc_c + 1e-4);  // no jitter beyond the source's own acceleration
  EXPECT_LT(max_render_gap, 1e-4);
  EXPECT_LT(max_rot_gap, 1e-5);
}

namespace {
struct RxBone {
  glm::vec3 pos;
  glm::quat rot;
};
// liblo on an ephemeral loopback port, keeping the last Bone/Pos of each bone and the T count.
struct BoneReceiver {
  lo_server server = lo_server_new_with_proto(nullptr, LO_UDP, nullptr);
  std::map<std::string, RxBone> bones;
  int frames = 0;
  BoneReceiver() { lo_server_add_method(server, nullptr, nullptr, &BoneReceiver::on, this); }
  ~BoneReceiver() { lo_server_free(server); }
  static int on(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* self) {
    auto* r = static_cast<BoneReceiver*>(self);
    if (std::string(path) == "/VMC/Ext/T") ++r->frames;
    if (std::string(path) == "/VMC/Ext/Bone/Pos" && argc == 8 && std::string(types) == "sfffffff") {
      // liblo's arguments are only 4-byte aligned: copy the floats out rather than read the union.
      float v[7];
      for (int k = 0; k < 7; ++k) std::memcpy(&v[k], argv[k + 1], sizeof(float));
      r->bones[reinterpret_cast<const char*>(argv[0])] = {{v[0], v[1], v[2]}, glm::quat(v[6], v[3], v[4], v[5])};
    }
    return 0;
  }
  void pump_until_frames(int n) {
    for (int idle = 0; idle < 50 && frames < n;) idle = lo_server_recv_noblock(server, 100) > 0 ? 0 : idle + 1;
  }
};
}  // namespace

TEST(VrmRetarget, VmcSinkSendsTheAvatarsBonesSolved) {
  const Loaded& l = loaded();
  BoneReceiver rx;
  ASSERT_NE(rx.server, nullptr);
  vtuber::VmcOptions o;
  o.port = lo_server_get_port(rx.server);
  vtuber::VmcSink sink(o, l.skel);
  ASSERT_TRUE(sink.retargeting());
  TimedPose tp;
  tp.pose = gesture(7);
  sink.on_pose(tp);
  rx.pump_until_frames(1);
  sink.close();
  ASSERT_EQ(rx.frames, 1);
  // The avatar's bones, by name, and nothing it lacks.
  std::set<std::string> names;
  for (const auto& [n, b] : rx.bones) names.insert(n);
  std::set<std::string> want;
  for (const auto& b : l.skel.bones) want.insert(b.name);
  EXPECT_EQ(names, want);
  // Its own rest offsets and the solver's rotations, in Unity space (X mirrored).
  Retargeter fresh(l.skel);
  const RetargetPose sol = fresh.solve(gesture(7));
  for (int i = 1; i < l.skel.size(); ++i) {
    const RetargetBone& b = l.skel.bones[i];
    const RxBone& got = rx.bones.at(b.name);
    EXPECT_LT(glm::length(got.pos - glm::vec3(-b.rest_translation.x, b.rest_translation.y, b.rest_translation.z)), 1e-6f)
        << b.name;
    const glm::quat q = sol.local_rotations[i];
    EXPECT_GT(std::abs(glm::dot(got.rot, glm::quat(q.w, q.x, -q.y, -q.z))), 1.0f - 1e-6f) << b.name;
  }
}

// The Ceres solve runs on the sink's thread: the motion tick's on_pose() only queues the pose.
// The calling thread's own CPU time for on_pose() against that of a solve on the same thread (no
// wall-clock threshold, and the scheduler running the solver first does not count): before, each
// on_pose() cost a whole solve.
TEST(VrmRetarget, VmcSinkSolvesOffTheCallersThread) {
  const Loaded& l = loaded();
  BoneReceiver rx;
  ASSERT_NE(rx.server, nullptr);
  vtuber::VmcOptions o;
  o.port = lo_server_get_port(rx.server);
  vtuber::VmcSink sink(o, l.skel);
  Retargeter direct(l.skel);
  auto thread_cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
  };
  std::vector<double> push_s, solve_s;
  for (int k = 0; k < 6; ++k) {
    TimedPose tp;
    tp.frame = k;
    tp.time = k / 30.0;
    tp.pose = gesture(k);
    double t0 = thread_cpu();
    (void)direct.solve(tp.pose);
    solve_s.push_back(thread_cpu() - t0);
    t0 = thread_cpu();
    sink.on_pose(tp);
    push_s.push_back(thread_cpu() - t0);
    rx.pump_until_frames(k + 1);  // one at a time, so the queue never drops
  }
  sink.close();
  EXPECT_EQ(rx.frames, 6);
  EXPECT_EQ(sink.stats().dropped, 0u);
  std::sort(push_s.begin(), push_s.end());
  std::sort(solve_s.begin(), solve_s.end());
  EXPECT_LT(push_s[3], 0.2 * solve_s[3]) << "on_pose " << push_s[3] * 1e6 << " us vs solve " << solve_s[3] * 1e6 << " us";
}

// What a receiver shows for the retargeted stream agrees with the plain stream for both VRM
// versions, in Unity's axes: the Hips turn the same way (a VRM 0.x file faces -Z, and sending its
// turn along showed the avatar from behind), left stays left and every limb points where the
// plain stream's does (the A-pose avatar's proportions differ, so directions, not positions).
TEST(VrmRetarget, RetargetedStreamFacesAndSidesAsThePlainStream) {
  const Skeleton& canon = canonical_skeleton();
  std::vector<int> canon_parent;
  for (const Bone& b : canon.bones) canon_parent.push_back(b.parent);
  for (int version : {0, 1}) {
    SCOPED_TRACE("VRM " + std::to_string(version));
    const Loaded& l = loaded(version);
    ASSERT_EQ(l.avatar.kind, version == 0 ? "vrm0" : "vrm1");
    std::vector<int> parent;
    for (const RetargetBone& b : l.skel.bones) parent.push_back(b.parent);
    Retargeter rt(l.skel);
    for (int t : {0, 12, 40}) {
      const Pose p = gesture(t);
      const auto plain = unity_world(vtuber::pose_to_vmc(p, canon, 0.0f), canon_parent);
      const auto tgt = unity_world(vtuber::retargeted_to_vmc(rt.solve(p), l.skel, 0.0f), parent);
      const glm::quat hp = plain.at("Hips").second, ht = tgt.at("Hips").second;
      EXPECT_GT(std::abs(glm::dot(hp, ht)), std::cos(glm::radians(2.0f) / 2)) << "frame " << t << ": the Hips turn differently";
      // Forward (+Z) stays forward and the character's left (Unity -X) stays left.
      EXPECT_GT((ht * glm::vec3(0, 0, 1)).z, 0.9f);
      const glm::vec3 hips = tgt.at("Hips").first, hips_plain = plain.at("Hips").first;
      for (const char* bone : {"LeftHand", "RightHand", "LeftLowerArm", "RightLowerArm", "Head", "LeftFoot", "RightFoot"}) {
        const glm::vec3 a = glm::normalize(plain.at(bone).first - hips_plain), b = glm::normalize(tgt.at(bone).first - hips);
        EXPECT_GT(glm::dot(a, b), std::cos(glm::radians(12.0f))) << "frame " << t << ": " << bone << " points elsewhere";
      }
      EXPECT_LT(tgt.at("LeftUpperArm").first.x - hips.x, 0.0f) << "the left arm is on the receiver's left (-X)";
      EXPECT_GT(tgt.at("RightUpperArm").first.x - hips.x, 0.0f);
    }
  }
}

// The same on the shared VRM 0.x avatar (a chibi: other proportions, so looser directions).
TEST(VrmRetarget, SharedVrm0AvatarStreamsFacingForward) {
  const std::string path = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/Godette_vrm_v4.vrm";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  const render::Avatar av = render::load_avatar(path);
  const RetargetSkeleton skel = render::retarget_skeleton(av);
  const Skeleton& canon = canonical_skeleton();
  std::vector<int> canon_parent, parent;
  for (const Bone& b : canon.bones) canon_parent.push_back(b.parent);
  for (const RetargetBone& b : skel.bones) parent.push_back(b.parent);
  Retargeter rt(skel);
  const Pose p = gesture(20);
  const auto plain = unity_world(vtuber::pose_to_vmc(p, canon, 0.0f), canon_parent);
  const auto tgt = unity_world(vtuber::retargeted_to_vmc(rt.solve(p), skel, 0.0f), parent);
  EXPECT_GT(std::abs(glm::dot(plain.at("Hips").second, tgt.at("Hips").second)), std::cos(glm::radians(3.0f) / 2));
  const glm::vec3 hips = tgt.at("Hips").first, hips_plain = plain.at("Hips").first;
  for (const char* bone : {"LeftHand", "RightHand", "Head", "LeftFoot", "RightFoot"}) {
    const glm::vec3 a = glm::normalize(plain.at(bone).first - hips_plain), b = glm::normalize(tgt.at(bone).first - hips);
    EXPECT_GT(glm::dot(a, b), std::cos(glm::radians(25.0f))) << bone;
  }
  EXPECT_LT(tgt.at("LeftHand").first.x - hips.x, 0.0f);
}

// An avatar that looks by eye bones gets them in the retargeted stream too: each eye turns by its
// range map (45 of 90 degrees: 5 of 10) toward the avatar's left (Unity -X) for a look left and up
// for a look up, about the head as it is posed, for both VRM versions.
TEST(VrmRetarget, RetargetedStreamTurnsTheEyeBones) {
  for (int version : {0, 1}) {
    SCOPED_TRACE("VRM " + std::to_string(version));
    render::Avatar av = loaded(version).avatar;
    const int head = av.humanoid[bone_index("Head")];
    ASSERT_GE(head, 0);
    for (float sx : {1.0f, -1.0f}) {
      render::AvatarNode eye;
      eye.name = sx > 0 ? "J_Adj_L_FaceEye" : "J_Adj_R_FaceEye";
      eye.parent = head;
      eye.translation = glm::normalize(av.orientation) * glm::vec3(sx * 0.03f, 0.07f, 0.08f);  // in the file's axes
      av.nodes.push_back(eye);
    }
    av.eye_nodes = {static_cast<int>(av.nodes.size()) - 2, static_cast<int>(av.nodes.size()) - 1};
    av.look_at = render::Avatar::LookAt::Bone;
    av.look_ranges = LookRanges::bones();
    const RetargetSkeleton skel = render::retarget_skeleton(av);
    ASSERT_TRUE(skel.eyes.present);
    std::vector<int> parent;
    for (const RetargetBone& b : skel.bones) parent.push_back(b.parent);
    parent.push_back(skel.find("Head"));
    parent.push_back(skel.find("Head"));
    Retargeter rt(skel);
    const RetargetPose solved = rt.solve(gesture(12));
    auto eyes_for = [&](float yaw, float pitch) {
      FaceWeights f;
      f.valid = true;
      f.gaze_yaw = yaw, f.gaze_pitch = pitch;
      vtuber::VmcFrame frame = vtuber::retargeted_to_vmc(solved, skel, 0.0f);
      vtuber::add_retargeted_eyes(frame, skel, f);
      EXPECT_EQ(frame.bones.size(), parent.size());
      return unity_world(frame, parent);
    };
    const auto ahead = eyes_for(0, 0), left = eyes_for(45, 0), up = eyes_for(0, 45);
    const glm::quat head_rot = ahead.at("Head").second;
    for (const char* e : {"LeftEye", "RightEye"}) {
      const glm::vec3 f0 = ahead.at(e).second * glm::vec3(0, 0, 1), fl = left.at(e).second * glm::vec3(0, 0, 1),
                      fu = up.at(e).second * glm::vec3(0, 0, 1);
      EXPECT_NEAR(glm::degrees(std::acos(std::clamp(glm::dot(f0, fl), -1.0f, 1.0f))), 5.0f, 0.2f) << e;
      EXPECT_GT(glm::dot(fl - f0, head_rot * glm::vec3(-1, 0, 0)), 0.0f) << e << ": a look left turns it to the avatar's left";
      EXPECT_GT(glm::dot(fu - f0, head_rot * glm::vec3(0, 1, 0)), 0.0f) << e << ": a look up turns it up";
      // It sits at its own rest offset under the Head, on its side (the left eye on Unity's -X).
      const glm::vec3 local = glm::inverse(head_rot) * (ahead.at(e).first - ahead.at("Head").first);
      EXPECT_NEAR(std::abs(local.x), 0.03f, 1e-4f);
      EXPECT_LT(std::string(e) == "LeftEye" ? local.x : -local.x, 0.0f);
    }
  }
}
