// The built-in avatar, generated from the canonical skeleton's rest pose: a smooth lofted torso,
// tapered capsules for limbs and phalanges, a palm per hand, an ellipsoid head with hair, eyes,
// ears and a nose (so the facing direction reads at a glance), and shoes. Every piece is skinned
// to its bone with linear blends across each joint so elbows, knees and knuckles bend smoothly.
#include <cmath>
#include <functional>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "runtime/render/avatar.h"

namespace motus::render {
namespace {

struct Weights {
  std::array<uint16_t, 4> j{};
  std::array<float, 4> w{1, 0, 0, 0};
};

Weights rigid(int bone) {
  Weights r;
  r.j[0] = static_cast<uint16_t>(bone);
  return r;
}

Weights blend(int a, int b, float t) {  // t = 0 -> all a, 1 -> all b
  t = glm::clamp(t, 0.0f, 1.0f);
  Weights r;
  r.j = {static_cast<uint16_t>(a), static_cast<uint16_t>(b), 0, 0};
  r.w = {1.0f - t, t, 0, 0};
  return r;
}

struct Ring {
  glm::vec3 center;
  glm::vec3 u, v;  // unit axes of the cross-section
  float ru, rv;
  Weights weights;
  glm::vec4 color;
};

// Colours are picked in sRGB and stored linear, as glTF vertex colours are.
glm::vec4 srgb(float r, float g, float b) { return {std::pow(r, 2.2f), std::pow(g, 2.2f), std::pow(b, 2.2f), 1.0f}; }

const glm::vec4 kSkin = srgb(0.93f, 0.74f, 0.62f);
const glm::vec4 kShirt = srgb(0.20f, 0.45f, 0.66f);
const glm::vec4 kPants = srgb(0.20f, 0.22f, 0.30f);
const glm::vec4 kShoe = srgb(0.18f, 0.13f, 0.11f);
const glm::vec4 kHair = srgb(0.28f, 0.17f, 0.10f);
const glm::vec4 kEye = srgb(0.08f, 0.08f, 0.10f);
const glm::vec4 kWhite = srgb(0.97f, 0.97f, 0.97f);
const glm::vec4 kLip = srgb(0.75f, 0.42f, 0.40f);
const glm::vec4 kMouth = srgb(0.30f, 0.08f, 0.09f);

class Builder {
 public:
  explicit Builder(AvatarMesh& mesh, int segments) : mesh_(mesh), seg_(segments) {}
  // Segments around each ring from here on: small parts (fingers) need far fewer to look round
  // at any size they reach on screen, and every triangle costs a software rasterizer time.
  void set_segments(int segments) { seg_ = segments; }

  // A closed tube through `rings`, capped with a pole at each end.
  void tube(const std::vector<Ring>& rings, glm::vec3 start_pole, glm::vec3 end_pole) {
    const uint32_t base = static_cast<uint32_t>(mesh_.vertices.size());
    for (const Ring& r : rings)
      for (int s = 0; s < seg_; ++s) {
        float a = glm::two_pi<float>() * s / seg_;
        add(r.center + r.u * (r.ru * std::cos(a)) + r.v * (r.rv * std::sin(a)), r.weights, r.color);
      }
    const uint32_t p0 = static_cast<uint32_t>(mesh_.vertices.size());
    add(start_pole, rings.front().weights, rings.front().color);
    const uint32_t p1 = p0 + 1;
    add(end_pole, rings.back().weights, rings.back().color);
    const uint32_t nr = static_cast<uint32_t>(rings.size());
    for (uint32_t i = 0; i + 1 < nr; ++i)
      for (int s = 0; s < seg_; ++s) {
        uint32_t a = base + i * seg_ + s, b = base + i * seg_ + (s + 1) % seg_;
        uint32_t c = a + seg_, d = b + seg_;
        tri(a, c, b);
        tri(b, c, d);
      }
    for (int s = 0; s < seg_; ++s) {
      tri(p0, base + s, base + (s + 1) % seg_);
      uint32_t last = base + (nr - 1) * seg_;
      tri(p1, last + (s + 1) % seg_, last + s);
    }
    smooth_normals(base);
  }

  // A tapered capsule from a (radius ra) to b (radius rb); weight(t) with t in [0,1] along a->b
  // (negative / >1 on the caps); colour(t) likewise.
  void capsule(glm::vec3 a, glm::vec3 b, float ra, float rb, const std::function<Weights(float)>& weight,
               const std::function<glm::vec4(float)>& color, glm::vec3 up_hint = {0, 1, 0}, float flat = 1.0f) {
    glm::vec3 dir = b - a;
    float len = glm::length(dir);
    dir /= len;
    glm::vec3 u = glm::cross(dir, up_hint);
    if (glm::length(u) < 1e-4f) u = glm::cross(dir, glm::vec3(0, 0, 1));
    u = glm::normalize(u);
    glm::vec3 v = glm::normalize(glm::cross(u, dir));
    std::vector<Ring> rings;
    const int cap = seg_ >= 16 ? 4 : 2, body = std::max(3, static_cast<int>(len / 0.02f));
    auto ring_at = [&](float along, float radius) {
      float t = along / len;
      rings.push_back({a + dir * along, u, v, radius, radius * flat, weight(t), color(t)});
    };
    for (int i = 1; i <= cap; ++i) {
      float phi = glm::half_pi<float>() * i / (cap + 0.0f);
      ring_at(-ra * std::cos(phi), ra * std::sin(phi));
    }
    for (int i = 1; i < body; ++i) {
      float t = static_cast<float>(i) / body;
      ring_at(len * t, glm::mix(ra, rb, t));
    }
    for (int i = cap; i >= 1; --i) {
      float phi = glm::half_pi<float>() * i / (cap + 0.0f);
      ring_at(len + rb * std::cos(phi), rb * std::sin(phi));
    }
    tube(rings, a - dir * ra, b + dir * rb);
  }

  // An ellipsoid with semi-axes `radii` along the columns of `axes`.
  void ellipsoid(glm::vec3 c, glm::vec3 radii, glm::mat3 axes, const std::function<Weights(glm::vec3)>& weight,
                 glm::vec4 color, int stacks = 10) {
    glm::vec3 ax = axes[0], ay = axes[1], az = axes[2];
    std::vector<Ring> rings;
    for (int i = 1; i < stacks; ++i) {
      float th = glm::pi<float>() * i / stacks;
      glm::vec3 center = c + ay * (-radii.y * std::cos(th));
      rings.push_back({center, ax, az, radii.x * std::sin(th), radii.z * std::sin(th), weight(center), color});
    }
    tube(rings, c - ay * radii.y, c + ay * radii.y);
  }

 private:
  void add(glm::vec3 p, const Weights& w, glm::vec4 color) {
    AvatarVertex v;
    v.position = p;
    v.color = color;
    v.joints = w.j;
    v.weights = w.w;
    mesh_.vertices.push_back(v);
  }
  void tri(uint32_t a, uint32_t b, uint32_t c) {
    mesh_.indices.insert(mesh_.indices.end(), {a, b, c});
    tri_start_ = std::min(tri_start_, mesh_.indices.size() - 3);
  }
  void smooth_normals(uint32_t first_vertex) {
    for (size_t i = first_vertex; i < mesh_.vertices.size(); ++i) mesh_.vertices[i].normal = glm::vec3(0.0f);
    for (size_t i = tri_start_; i + 2 < mesh_.indices.size(); i += 3) {
      auto& a = mesh_.vertices[mesh_.indices[i]];
      auto& b = mesh_.vertices[mesh_.indices[i + 1]];
      auto& c = mesh_.vertices[mesh_.indices[i + 2]];
      glm::vec3 n = glm::cross(b.position - a.position, c.position - a.position);
      a.normal += n;
      b.normal += n;
      c.normal += n;
    }
    for (size_t i = first_vertex; i < mesh_.vertices.size(); ++i) {
      float l = glm::length(mesh_.vertices[i].normal);
      mesh_.vertices[i].normal = l > 0 ? mesh_.vertices[i].normal / l : glm::vec3(0, 1, 0);
    }
    tri_start_ = SIZE_MAX;
  }

  AvatarMesh& mesh_;
  int seg_;
  size_t tri_start_ = SIZE_MAX;
};

std::function<glm::vec4(float)> solid(glm::vec4 c) {
  return [c](float) { return c; };
}

// The parts of the face that move: lips with the mouth's dark inside, eyelids and brows, drawn
// at one shape. Every shape builds the same vertices in the same order, so the difference of two
// builds is a morph target.
struct FaceShape {
  glm::vec3 lips{0.022f, 0.0055f, 0.008f};  // the lips' semi-axes
  glm::vec2 inside{0.017f, 0.0003f};        // the dark opening's half width and height
  float jaw = 0.0f;                         // how far the mouth's centre drops (m)
  float lids = 0.0f;                        // 0 open, 1 closed
  float brow_lift = 0.0f;                   // m, up positive
  float brow_tilt = 0.0f;                   // radians, positive = inner ends down (a frown)
  glm::vec2 pupils{0.0f};                   // the pupils' shift across the eyes (m, + = the avatar's left, up)
};

void build_face(AvatarMesh& mesh, const FaceShape& f, glm::vec3 hc, int head) {
  Builder build(mesh, 12);
  const glm::mat3 I(1.0f);
  auto hw = [&](glm::vec3) { return rigid(head); };
  const glm::vec3 mouth = hc + glm::vec3(0, -0.055f - f.jaw, 0.085f);
  build.ellipsoid(mouth, f.lips, I, hw, kLip, 6);
  // The opening sits just proud of the lips' front, inside their outline.
  const float depth = 0.006f;
  build.ellipsoid(mouth + glm::vec3(0, 0, f.lips.z - 0.5f * depth), {f.inside.x, f.inside.y, depth}, I, hw, kMouth, 6);
  for (float sx : {-1.0f, 1.0f}) {
    const glm::vec3 eye = hc + glm::vec3(sx * 0.032f, 0.012f, 0.082f);
    // The pupil slides over the eye's white (the Look* targets), under the lid.
    build.ellipsoid(eye + glm::vec3(f.pupils.x, f.pupils.y, 0.008f - 0.25f * glm::length(f.pupils)), {0.009f, 0.009f, 0.005f}, I, hw,
                    kEye, 8);
    // The upper lid: a thin fold above the eye that slides down over it.
    const float ry = glm::mix(0.0015f, 0.0135f, f.lids);
    build.ellipsoid(eye + glm::vec3(0, glm::mix(0.0125f, 0.0f, f.lids), 0.001f), {0.0185f, ry, 0.0135f}, I, hw, kSkin, 8);
    const float a = sx * f.brow_tilt;
    const glm::mat3 tilt(glm::vec3(std::cos(a), std::sin(a), 0), glm::vec3(-std::sin(a), std::cos(a), 0), glm::vec3(0, 0, 1));
    build.ellipsoid(eye + glm::vec3(0, 0.024f + f.brow_lift, 0.004f), {0.019f, 0.004f, 0.006f}, tilt, hw, kHair, 6);
  }
}

// The default avatar's face mesh, its morph targets and the presets bound to them.
void add_face(Avatar& av, glm::vec3 hc, int head) {
  AvatarMesh face;
  face.skin = 0;
  build_face(face, FaceShape{}, hc, head);
  face.primitives.push_back({0, static_cast<uint32_t>(face.indices.size()), 0});
  auto target = [&](const FaceShape& shape) {
    AvatarMesh other;
    build_face(other, shape, hc, head);
    AvatarMorph t;
    for (size_t v = 0; v < face.vertices.size(); ++v) {
      const glm::vec3 d = other.vertices[v].position - face.vertices[v].position;
      const glm::vec3 n = other.vertices[v].normal - face.vertices[v].normal;
      if (glm::length(d) < 1e-7f && glm::length(n) < 1e-6f) continue;
      t.vertices.push_back(static_cast<uint32_t>(v));
      t.position.push_back(d);
      t.normal.push_back(n);
    }
    face.morphs.push_back(std::move(t));
    return static_cast<int>(face.morphs.size()) - 1;
  };
  auto vowel = [&](glm::vec3 lips, glm::vec2 inside, float jaw) {
    FaceShape s;
    s.lips = lips, s.inside = inside, s.jaw = jaw;
    return target(s);
  };
  const int a = vowel({0.021f, 0.016f, 0.008f}, {0.016f, 0.0125f}, 0.006f);
  const int i = vowel({0.027f, 0.008f, 0.008f}, {0.022f, 0.003f}, 0.001f);
  const int u = vowel({0.013f, 0.009f, 0.012f}, {0.007f, 0.005f}, 0.001f);
  const int e = vowel({0.025f, 0.011f, 0.008f}, {0.019f, 0.007f}, 0.003f);
  const int o = vowel({0.016f, 0.014f, 0.010f}, {0.011f, 0.010f}, 0.004f);
  FaceShape s;
  s.lids = 1.0f;
  const int closed = target(s);
  s = {};
  s.brow_lift = -0.004f, s.brow_tilt = 0.35f;
  const int frown = target(s);
  s = {};
  s.brow_lift = 0.003f, s.brow_tilt = -0.35f;
  const int worry = target(s);
  s = {};
  s.brow_lift = 0.006f;
  const int raised = target(s);
  // The looks: the pupils at the edge of the whites.
  int look[kLookDirs];
  const glm::vec2 shift[kLookDirs] = {{0, 0.0045f}, {0, -0.005f}, {0.0075f, 0}, {-0.0075f, 0}};
  for (int d = 0; d < kLookDirs; ++d) {
    s = {};
    s.pupils = shift[d];
    look[d] = target(s);
  }
  const int mesh = static_cast<int>(av.meshes.size());
  av.meshes.push_back(std::move(face));
  auto bind = [&](FacePreset p, std::initializer_list<std::pair<int, float>> binds) {
    for (const auto& [morph, w] : binds) av.expressions[static_cast<int>(p)].binds.push_back({mesh, morph, w});
  };
  bind(FacePreset::A, {{a, 1.0f}});
  bind(FacePreset::I, {{i, 1.0f}});
  bind(FacePreset::U, {{u, 1.0f}});
  bind(FacePreset::E, {{e, 1.0f}});
  bind(FacePreset::O, {{o, 1.0f}});
  bind(FacePreset::Blink, {{closed, 1.0f}});
  bind(FacePreset::Joy, {{i, 0.5f}, {raised, 0.6f}, {closed, 0.3f}});
  bind(FacePreset::Angry, {{frown, 1.0f}, {closed, 0.15f}});
  bind(FacePreset::Sorrow, {{worry, 1.0f}, {closed, 0.25f}});
  bind(FacePreset::Fun, {{i, 0.3f}, {raised, 0.3f}});
  // The pupils reach the edge of the whites at a 30 degree look (about as far as eyes turn).
  av.look_at = Avatar::LookAt::Expression;
  av.look_ranges = {{30, 1}, {30, 1}, {30, 1}, {30, 1}};
  for (int d = 0; d < kLookDirs; ++d) av.look[static_cast<size_t>(d)].binds.push_back({mesh, look[d], 1.0f});
}

}  // namespace

size_t Avatar::triangle_count() const {
  size_t n = 0;
  for (const auto& m : meshes) n += m.indices.size() / 3;
  return n;
}

Avatar make_default_avatar() {
  const Skeleton& skel = canonical_skeleton();
  Avatar av;
  av.name = "motus default";
  av.kind = "default";
  std::vector<glm::vec3> P(skel.size());
  AvatarSkin skin;
  for (int b = 0; b < skel.size(); ++b) {
    const Bone& bone = skel.bones[b];
    AvatarNode node;
    node.name = bone.name;
    node.parent = bone.parent;
    node.translation = bone.offset;
    av.nodes.push_back(node);
    P[b] = bone.parent < 0 ? bone.offset : P[bone.parent] + bone.offset;
    av.humanoid[b] = b;
    skin.joints.push_back(b);
    skin.inverse_bind.push_back(glm::translate(glm::mat4(1.0f), -P[b]));
  }
  av.skins.push_back(skin);
  av.materials.push_back(AvatarMaterial{});

  AvatarMesh mesh;
  mesh.skin = 0;
  Builder build(mesh, 20);
  auto B = [&](const char* name) { return skel.find(name); };
  auto tip = [&](int b) { return P[b] + skel.bones[b].tip.value_or(glm::vec3(0.0f)); };
  const glm::mat3 I(1.0f);
  glm::vec3 face_center(0.0f);

  // Torso: elliptical rings lofted up the spine; weights are hat functions centred on each
  // spine segment so bending the spine creases nowhere.
  {
    const int hips = B("Hips"), spine = B("Spine"), chest = B("Chest"), upper = B("UpperChest");
    const float yc[4] = {0.5f * (P[hips].y + P[spine].y) - 0.03f, 0.5f * (P[spine].y + P[chest].y),
                         0.5f * (P[chest].y + P[upper].y), P[upper].y + 0.07f};
    const int bones[4] = {hips, spine, chest, upper};
    auto torso_w = [&](float y) {
      if (y <= yc[0]) return rigid(bones[0]);
      for (int k = 0; k < 3; ++k)
        if (y <= yc[k + 1]) return blend(bones[k], bones[k + 1], (y - yc[k]) / (yc[k + 1] - yc[k]));
      return rigid(bones[3]);
    };
    struct Section {
      float y, rx, rz, dz;
    };
    const float h = P[hips].y, top = P[B("Neck")].y;
    const Section sections[] = {
        {h - 0.11f, 0.135f, 0.095f, 0.0f},  {h - 0.06f, 0.155f, 0.105f, 0.0f}, {h, 0.150f, 0.100f, 0.0f},
        {h + 0.07f, 0.135f, 0.090f, 0.0f},  {h + 0.15f, 0.130f, 0.088f, 0.005f}, {h + 0.24f, 0.145f, 0.098f, 0.012f},
        {h + 0.33f, 0.160f, 0.105f, 0.012f}, {h + 0.41f, 0.165f, 0.098f, 0.005f}, {top - 0.035f, 0.150f, 0.085f, 0.0f},
        {top - 0.012f, 0.11f, 0.07f, 0.0f}, {top + 0.005f, 0.07f, 0.055f, 0.0f}};
    std::vector<Ring> rings;
    for (const Section& s : sections) {
      glm::vec4 c = s.y < h - 0.0f ? kPants : kShirt;
      rings.push_back({glm::vec3(0, s.y, s.dz), {1, 0, 0}, {0, 0, 1}, s.rx, s.rz, torso_w(s.y), c});
    }
    build.tube(rings, {0, h - 0.13f, 0}, {0, top + 0.005f, 0});
  }

  // Neck and head. The face looks down +Z: eyes, nose and mouth on the front, hair on the back.
  {
    const int neck = B("Neck"), head = B("Head"), upper = B("UpperChest");
    build.capsule(P[neck] + glm::vec3(0, -0.03f, 0), P[head] + glm::vec3(0, 0.02f, 0), 0.058f, 0.052f,
                  [&](float t) { return t < 0.3f ? blend(upper, neck, t / 0.3f + 0.5f) : blend(neck, head, (t - 0.5f) * 2.0f); },
                  solid(kSkin));
    const glm::vec3 hc = P[head] + glm::vec3(0, 0.07f, 0.012f);
    auto hw = [&](glm::vec3) { return rigid(head); };
    build.ellipsoid(hc, {0.083f, 0.108f, 0.095f}, I, hw, kSkin, 16);
    build.ellipsoid(hc + glm::vec3(0, 0.03f, -0.012f), {0.089f, 0.092f, 0.097f}, I, hw, kHair, 14);  // hair cap
    build.ellipsoid(hc + glm::vec3(0, -0.01f, -0.035f), {0.086f, 0.10f, 0.075f}, I, hw, kHair, 12);  // back of head
    build.set_segments(12);  // eyes, brows, ears, nose and mouth are a few pixels across
    for (float sx : {-1.0f, 1.0f}) {
      glm::vec3 eye = hc + glm::vec3(sx * 0.032f, 0.012f, 0.082f);
      build.ellipsoid(eye, {0.017f, 0.012f, 0.01f}, I, hw, kWhite, 8);  // the pupil is the face's (it looks)
      build.ellipsoid(hc + glm::vec3(sx * 0.084f, 0.0f, 0.0f), {0.012f, 0.026f, 0.018f}, I, hw, kSkin, 8);  // ear
    }
    glm::mat3 nose_axes(glm::vec3(1, 0, 0), glm::normalize(glm::vec3(0, 0.6f, 1.0f)), glm::vec3(0, 0, 1));
    nose_axes[2] = glm::normalize(glm::cross(nose_axes[0], nose_axes[1]));
    build.ellipsoid(hc + glm::vec3(0, -0.018f, 0.095f), {0.014f, 0.026f, 0.016f}, nose_axes, hw, kSkin, 8);
    build.set_segments(20);
    face_center = hc;
  }

  // Arms and hands, mirrored through the skeleton itself.
  for (const char* side : {"Left", "Right"}) {
    auto S = [&](const char* bone) { return B((std::string(side) + bone).c_str()); };
    const int upper_chest = B("UpperChest"), shoulder = S("Shoulder"), up = S("UpperArm"), lo = S("LowerArm"),
              hand = S("Hand");
    const float sx = P[up].x > 0 ? 1.0f : -1.0f;
    // Shoulder pad and deltoid.
    build.capsule(P[shoulder] + glm::vec3(-sx * 0.02f, -0.03f, 0), P[up], 0.055f, 0.058f,
                  [&](float t) { return t < 0.5f ? blend(upper_chest, shoulder, 0.5f + t) : blend(shoulder, up, (t - 0.5f) * 1.6f); },
                  solid(kShirt));
    build.capsule(P[up], P[lo], 0.052f, 0.040f,
                  [&](float t) { return t < 0.1f ? blend(shoulder, up, 0.5f + t * 5.0f) : t > 0.85f ? blend(up, lo, (t - 0.85f) / 0.3f) : rigid(up); },
                  [&](float t) { return t < 0.55f ? kShirt : kSkin; });
    build.capsule(P[lo], P[hand], 0.040f, 0.028f,
                  [&](float t) { return t < 0.15f ? blend(up, lo, 0.5f + t / 0.3f) : t > 0.9f ? blend(lo, hand, (t - 0.9f) / 0.2f) : rigid(lo); },
                  solid(kSkin));
    // Palm: a flattened capsule from the wrist towards the knuckles, the fingers fan out of it.
    const glm::vec3 knuckles = 0.5f * (P[S("IndexProximal")] + P[S("LittleProximal")]);
    build.capsule(P[hand] + glm::vec3(sx * 0.01f, 0, 0), knuckles - glm::vec3(sx * 0.012f, 0, 0), 0.032f, 0.036f,
                  [&](float t) { return t < 0.1f ? blend(lo, hand, 0.5f + t * 5.0f) : rigid(hand); }, solid(kSkin),
                  {0, 0, 1}, 0.55f);
    struct Finger {
      const char* name;
      float r;
    };
    build.set_segments(8);
    for (Finger f : {Finger{"Thumb", 0.0105f}, Finger{"Index", 0.0090f}, Finger{"Middle", 0.0092f},
                     Finger{"Ring", 0.0087f}, Finger{"Little", 0.0078f}}) {
      const std::string base = std::string(f.name);
      const int p = S((base + "Proximal").c_str()), m = S((base + "Intermediate").c_str()),
                d = S((base + "Distal").c_str());
      const int seg[3] = {p, m, d};
      for (int k = 0; k < 3; ++k) {
        const int b = seg[k], parent = k == 0 ? hand : seg[k - 1];
        const glm::vec3 a = P[b], e = k < 2 ? P[seg[k + 1]] : tip(b);
        const float r0 = f.r * (1.0f - 0.08f * k), r1 = f.r * (1.0f - 0.08f * (k + 1));
        build.capsule(a, e, r0, r1,
                      [&, b, parent](float t) { return t < 0.2f ? blend(parent, b, 0.5f + t * 2.5f) : rigid(b); },
                      solid(kSkin), {0, 1, 0}, 0.9f);
      }
    }
    build.set_segments(20);
  }

  // Legs and shoes.
  for (const char* side : {"Left", "Right"}) {
    auto S = [&](const char* bone) { return B((std::string(side) + bone).c_str()); };
    const int hips = B("Hips"), up = S("UpperLeg"), lo = S("LowerLeg"), foot = S("Foot"), toes = S("Toes");
    build.capsule(P[up] + glm::vec3(0, 0.03f, 0), P[lo], 0.080f, 0.056f,
                  [&](float t) { return t < 0.1f ? blend(hips, up, 0.5f + t * 5.0f) : t > 0.88f ? blend(up, lo, (t - 0.88f) / 0.24f) : rigid(up); },
                  solid(kPants));
    build.capsule(P[lo], P[foot], 0.056f, 0.042f,
                  [&](float t) { return t < 0.12f ? blend(up, lo, 0.5f + t / 0.24f) : t > 0.92f ? blend(lo, foot, (t - 0.92f) / 0.16f) : rigid(lo); },
                  [&](float t) { return t > 0.93f ? kShoe : kPants; });
    const glm::vec3 heel = P[foot] + glm::vec3(0, -0.035f, -0.03f);
    build.capsule(heel, P[toes] + glm::vec3(0, 0.005f, 0), 0.042f, 0.040f,
                  [&](float t) { return t > 0.85f ? blend(foot, toes, (t - 0.85f) / 0.3f) : rigid(foot); }, solid(kShoe),
                  {0, 1, 0}, 0.75f);
    build.capsule(P[toes] + glm::vec3(0, 0.005f, 0), tip(toes) + glm::vec3(0, 0.004f, 0), 0.040f, 0.034f,
                  [&](float) { return rigid(toes); }, solid(kShoe), {0, 1, 0}, 0.7f);
  }

  mesh.primitives.push_back({0, static_cast<uint32_t>(mesh.indices.size()), 0});
  av.meshes.push_back(std::move(mesh));
  add_face(av, face_center, B("Head"));
  return av;
}

Avatar densify_avatar(const Avatar& avatar, size_t min_triangles) {
  Avatar out = avatar;
  while (out.triangle_count() < min_triangles) {
    for (auto& m : out.meshes) {
      if (!m.morphs.empty()) continue;  // midpoints would not follow the targets
      std::vector<uint32_t> idx;
      idx.reserve(m.indices.size() * 4);
      for (auto& p : m.primitives) {
        uint32_t first = static_cast<uint32_t>(idx.size());
        for (uint32_t i = p.first_index; i < p.first_index + p.index_count; i += 3) {
          uint32_t a = m.indices[i], b = m.indices[i + 1], c = m.indices[i + 2];
          auto mid = [&](uint32_t x, uint32_t y) {
            AvatarVertex v = m.vertices[x];
            const AvatarVertex& w = m.vertices[y];
            v.position = 0.5f * (v.position + w.position);
            v.normal = glm::normalize(v.normal + w.normal + glm::vec3(1e-6f));
            v.uv = 0.5f * (v.uv + w.uv);
            m.vertices.push_back(v);
            return static_cast<uint32_t>(m.vertices.size() - 1);
          };
          uint32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
          idx.insert(idx.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
        }
        p.first_index = first;
        p.index_count = static_cast<uint32_t>(idx.size()) - first;
      }
      m.indices = std::move(idx);
    }
  }
  return out;
}

}  // namespace motus::render
