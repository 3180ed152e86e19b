// Faces on screen: the default avatar's mouth, eyelids and brows, and the shared VRM 0.x avatar's
// blend shape groups, move where a face is when the presets are set, and nowhere else.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include <glm/gtc/matrix_transform.hpp>

#include "runtime/render/avatar_face.h"
#include "runtime/render/renderer.h"
#include "tests/render/render_fixture.h"

using namespace motus;
using namespace motus::render;

namespace {

const std::string kGodette = std::string(MOTUS_SOURCE_DIR) + "/../shared/data/avatars/Godette_vrm_v4.vrm";

struct Change {
  int pixels = 0;
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;  // bounding box of the changed pixels
};

Change diff(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int w) {
  Change c;
  for (size_t i = 0; i + 3 < a.size(); i += 4) {
    const int d = std::abs(a[i] - b[i]) + std::abs(a[i + 1] - b[i + 1]) + std::abs(a[i + 2] - b[i + 2]);
    if (d <= 40) continue;
    const int x = static_cast<int>(i / 4) % w, y = static_cast<int>(i / 4) / w;
    ++c.pixels;
    c.x0 = std::min(c.x0, x), c.x1 = std::max(c.x1, x), c.y0 = std::min(c.y0, y), c.y1 = std::max(c.y1, y);
  }
  return c;
}

// Where a world point lands in the top-down image.
glm::vec2 on_screen(const Renderer& r, glm::vec3 p) {
  const glm::vec4 c = r.camera().proj * r.camera().view * glm::vec4(p, 1.0f);
  return {(c.x / c.w * 0.5f + 0.5f) * r.width(), (0.5f - c.y / c.w * 0.5f) * r.height()};
}

FaceWeights only(FacePreset p, float w) {
  FaceWeights f;
  f.valid = true;
  f[p] = w;
  return f;
}

std::vector<uint8_t> frame(Renderer& r, const FaceWeights& face) {
  std::vector<uint8_t> px;
  r.draw(rest_pose(), 0, face);
  r.read_rgba(px);
  return px;
}

// Draws neutral and with one preset, and checks the change is there, near `where` (a world point)
// within `radius` pixels, and modest in size.
void expect_local_change(Renderer& r, FacePreset p, glm::vec3 where, float radius, int min_pixels, const char* what) {
  const std::vector<uint8_t> neutral = frame(r, FaceWeights{});
  const std::vector<uint8_t> shown = frame(r, only(p, 1.0f));
  const Change c = diff(neutral, shown, r.width());
  SCOPED_TRACE(what);
  EXPECT_GE(c.pixels, min_pixels) << "the face did not change";
  const glm::vec2 at = on_screen(r, where);
  EXPECT_GE(c.x0, at.x - radius);
  EXPECT_LE(c.x1, at.x + radius);
  EXPECT_GE(c.y0, at.y - radius);
  EXPECT_LE(c.y1, at.y + radius);
  // And back: neutral again draws the neutral frame.
  const Change back = diff(neutral, frame(r, FaceWeights{}), r.width());
  EXPECT_EQ(back.pixels, 0);
}

}  // namespace

TEST(AvatarFace, DefaultAvatarMovesMouthEyelidsAndBrows) {
  const Avatar av = make_default_avatar();
  ASSERT_TRUE(av.has_face());
  for (int p = 0; p < kFacePresets; ++p) EXPECT_FALSE(av.expressions[p].binds.empty()) << kFacePresetNames[p];
  SceneOptions scene;
  scene.follow = false;
  Renderer r(rtest::osmesa(), av, 640, 360, scene);
  r.draw(rest_pose(), 0);
  const glm::vec3 head = r.posed().bone_positions[bone_index("Head")];
  // The head is ~22 cm tall: a face change must stay within it (~ its half height on screen).
  const float head_px = glm::distance(on_screen(r, head), on_screen(r, head + glm::vec3(0, 0.11f, 0)));
  ASSERT_GT(head_px, 10.0f);
  const glm::vec3 mouth = head + glm::vec3(0, 0.07f - 0.055f, 0.09f);
  const glm::vec3 eyes = head + glm::vec3(0, 0.07f + 0.012f, 0.09f);
  expect_local_change(r, FacePreset::A, mouth, 0.25f * head_px, 20, "A opens the mouth");
  expect_local_change(r, FacePreset::O, mouth, 0.25f * head_px, 10, "O rounds it");
  expect_local_change(r, FacePreset::Blink, eyes, 0.6f * head_px, 20, "Blink closes both eyes");
  expect_local_change(r, FacePreset::Angry, eyes + glm::vec3(0, 0.02f, 0), 0.5f * head_px, 5, "Angry frowns");
}

TEST(AvatarFace, VowelsAreDifferentShapes) {
  SceneOptions scene;
  scene.follow = false;
  Renderer r(rtest::osmesa(), make_default_avatar(), 640, 360, scene);
  std::vector<std::vector<uint8_t>> shots;
  for (FacePreset p : {FacePreset::A, FacePreset::I, FacePreset::U, FacePreset::E, FacePreset::O})
    shots.push_back(frame(r, only(p, 1.0f)));
  for (size_t a = 0; a < shots.size(); ++a)
    for (size_t b = a + 1; b < shots.size(); ++b)
      EXPECT_GT(diff(shots[a], shots[b], r.width()).pixels, 3) << kFacePresetNames[a] << " vs " << kFacePresetNames[b];
}

TEST(AvatarFace, SharedVrm0AvatarBlinksAndTalks) {
  if (!std::filesystem::exists(kGodette)) GTEST_SKIP() << "no " << kGodette;
  const Avatar av = load_avatar(kGodette);
  ASSERT_TRUE(av.has_face());
  // Its groups as the file defines them: A on target 5, Blink on 3 and 4, Joy on 9 and 10.
  const AvatarExpression& a = av.expressions[static_cast<int>(FacePreset::A)];
  ASSERT_EQ(a.binds.size(), 1u);
  EXPECT_EQ(a.binds[0].morph, 5);
  EXPECT_EQ(av.expressions[static_cast<int>(FacePreset::Blink)].binds.size(), 2u);
  EXPECT_EQ(av.expressions[static_cast<int>(FacePreset::Joy)].binds.size(), 2u);
  EXPECT_FLOAT_EQ(av.expressions[static_cast<int>(FacePreset::Joy)].binds[0].weight, 0.5f);
  SceneOptions scene;
  scene.follow = false;
  Renderer r(rtest::osmesa(), av, 640, 360, scene);
  r.draw(rest_pose(), 0);
  const glm::vec3 head = r.posed().bone_positions[bone_index("Head")];
  // The chibi head is large: its face spans ~ 0.25 m above the Head bone.
  const float head_px = glm::distance(on_screen(r, head), on_screen(r, head + glm::vec3(0, 0.25f, 0)));
  expect_local_change(r, FacePreset::A, head + glm::vec3(0, 0.05f, 0.1f), 0.5f * head_px, 10, "A opens Godette's mouth");
  expect_local_change(r, FacePreset::Blink, head + glm::vec3(0, 0.12f, 0.1f), 0.6f * head_px, 30, "Blink closes her eyes");
}

TEST(AvatarFace, MorphWeightsFollowTheVrmRules) {
  Avatar av;
  AvatarMesh mesh;
  mesh.morphs.resize(3);
  av.meshes.push_back(mesh);
  auto& ex = av.expressions;
  ex[static_cast<int>(FacePreset::A)].binds = {{0, 0, 1.0f}};
  ex[static_cast<int>(FacePreset::O)].binds = {{0, 0, 0.8f}};
  ex[static_cast<int>(FacePreset::Blink)].binds = {{0, 1, 1.0f}};
  ex[static_cast<int>(FacePreset::Joy)].binds = {{0, 2, 1.0f}};
  ex[static_cast<int>(FacePreset::Joy)].binary = true;
  ex[static_cast<int>(FacePreset::Angry)].mouth = AvatarExpression::Override::Blend;
  ex[static_cast<int>(FacePreset::Sorrow)].blink = AvatarExpression::Override::Block;
  std::vector<std::vector<float>> w;
  FaceWeights f;
  face_morph_weights(av, f, w);
  EXPECT_EQ(w[0], std::vector<float>(3, 0.0f)) << "no face: every target at rest";
  f.valid = true;
  f[FacePreset::A] = 0.6f;
  f[FacePreset::O] = 0.6f;
  f[FacePreset::Blink] = 0.7f;
  f[FacePreset::Joy] = 0.49f;
  face_morph_weights(av, f, w);
  EXPECT_FLOAT_EQ(w[0][0], 1.0f) << "binds add up, then clamp";
  EXPECT_FLOAT_EQ(w[0][1], 0.7f);
  EXPECT_FLOAT_EQ(w[0][2], 0.0f) << "a binary preset under 0.5 shows nothing";
  f[FacePreset::Joy] = 0.5f;
  f[FacePreset::A] = 0.5f;
  f[FacePreset::O] = 0.0f;
  f[FacePreset::Angry] = 0.25f;
  face_morph_weights(av, f, w);
  EXPECT_FLOAT_EQ(w[0][2], 1.0f) << "a binary preset at 0.5 shows fully";
  EXPECT_FLOAT_EQ(w[0][0], 0.5f * 0.75f) << "Angry at 0.25 blends the mouth down by a quarter";
  f[FacePreset::Sorrow] = 0.01f;
  face_morph_weights(av, f, w);
  EXPECT_FLOAT_EQ(w[0][1], 0.0f) << "Sorrow blocks blinking as soon as it shows";
}
