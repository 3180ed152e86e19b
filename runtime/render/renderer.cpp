#include "runtime/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <iterator>
#include <optional>
#include <utility>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "runtime/error.h"
#include "runtime/motion/skeleton.h"
#include "runtime/render/avatar_face.h"
#include "runtime/render/avatar_pose.h"
#include "runtime/render/shaders.h"
#include "runtime/render/text_quads.h"

namespace motus::render {

namespace {

struct MeshGpu {
  GLuint vao = 0, vbo = 0, ebo = 0;
  GLsizei vertex_count = 0;
  int joint_base = 0;  // first matrix of the mesh's skin in the joint buffer
};

struct Uniforms {
  GLint joint_matrices, joint_base, skinned, model, view_proj, texture, base_color, alpha_mode, alpha_cutoff, eye,
      shade_color, shade_textured, shading;
  void find(const GlApi& gl, GLuint p) {
    joint_matrices = gl.GetUniformLocation(p, "u_joint_matrices");
    joint_base = gl.GetUniformLocation(p, "u_joint_base");
    skinned = gl.GetUniformLocation(p, "u_skinned");
    model = gl.GetUniformLocation(p, "u_model");
    view_proj = gl.GetUniformLocation(p, "u_view_proj");
    texture = gl.GetUniformLocation(p, "u_texture");
    base_color = gl.GetUniformLocation(p, "u_base_color");
    alpha_mode = gl.GetUniformLocation(p, "u_alpha_mode");
    alpha_cutoff = gl.GetUniformLocation(p, "u_alpha_cutoff");
    eye = gl.GetUniformLocation(p, "u_eye");
    shade_color = gl.GetUniformLocation(p, "u_shade_color");
    shade_textured = gl.GetUniformLocation(p, "u_shade_textured");
    shading = gl.GetUniformLocation(p, "u_shading");
  }
};

// Canonical bones that cast a blob of contact shadow, with the blob's radius in metres.
struct Blob {
  const char* bone;
  float radius;
};
constexpr Blob kBlobs[] = {{"Hips", 0.20f},     {"LeftFoot", 0.07f},  {"RightFoot", 0.07f}, {"LeftToes", 0.06f},
                           {"RightToes", 0.06f}, {"LeftLowerLeg", 0.07f}, {"RightLowerLeg", 0.07f},
                           {"LeftHand", 0.06f},  {"RightHand", 0.06f}};

}  // namespace

// The avatar program's variants: [textured][alpha mask][MToon].
struct AvatarProgram {
  GLuint prog = 0;
  Uniforms u{};
};

// What a material draws with: a texture to sample, or none when the material has no texture or
// one of a single colour (folded into the colour: sampling costs a software rasterizer as much as
// the lighting does, and rigid robots and props are often coloured that way).
struct MaterialGpu {
  GLuint texture = 0;  // 0: untextured
  glm::vec4 color{1.0f};
  glm::vec3 shade{0.0f};  // MToon's shade colour (texture folded in when it is a single colour)
  bool shade_textured = false;
};

struct Renderer::Gpu {
  AvatarProgram avatar[2][2][2];
  std::vector<MaterialGpu> materials;
  GLuint feedback_prog = 0, ground_prog = 0, shadow_prog = 0, overlay_prog = 0;
  Uniforms feedback_u{};
  std::vector<MeshGpu> meshes;
  std::vector<GLuint> textures;
  GLuint white = 0;
  GLuint joint_buffer = 0, joint_texture = 0;
  std::vector<float> joint_data;
  // The morph target weights each mesh's vertex buffer holds now (empty: the bind-time vertices).
  bool has_face = false;
  std::vector<std::vector<float>> uploaded_morphs, wanted_morphs;
  std::vector<AvatarVertex> morphed;
  GLuint ground_vao = 0, ground_vbo = 0;
  GLsizei ground_vertices = 0;
  GLuint shadow_vao = 0, shadow_vbo = 0;
  GLuint overlay_vao = 0, overlay_vbo = 0;
  // Offscreen targets: multisampled (when msaa > 1) and the single-sample resolve.
  GLuint ms_fbo = 0, ms_color = 0, ms_depth = 0;
  GLuint fbo = 0, color = 0, depth = 0;
  bool resolved = false;
};

namespace {

// How far the avatar's mesh reaches above its Head bone and below its lowest foot bone in the
// rest pose, for the camera (metres, clamped to what a humanoid can mean).
std::pair<float, float> rest_extent(const Avatar& avatar) {
  PosedAvatar rest;
  pose_avatar(avatar, rest_pose(), rest);
  float top = -1e9f, bottom = 1e9f;
  for (const AvatarMesh& m : avatar.meshes)
    for (const AvatarVertex& v : m.vertices) {
      glm::vec4 p(0.0f);
      if (m.skin >= 0 && m.skin < static_cast<int>(rest.skin_matrices.size())) {
        const auto& mats = rest.skin_matrices[m.skin];
        for (int k = 0; k < 4; ++k)
          if (v.weights[k] > 0 && v.joints[k] < mats.size()) p += v.weights[k] * (mats[v.joints[k]] * glm::vec4(v.position, 1));
      } else if (m.node >= 0 && m.node < static_cast<int>(rest.node_world.size())) {
        p = rest.node_world[m.node] * glm::vec4(v.position, 1);
      } else {
        continue;
      }
      top = std::max(top, p.y);
      bottom = std::min(bottom, p.y);
    }
  const glm::vec3 head = rest.bone_positions[bone_index("Head")];
  float feet = head.y;
  for (const char* b : {"LeftFoot", "RightFoot", "LeftToes", "RightToes"})
    if (const int i = bone_index(b); i >= 0) feet = std::min(feet, rest.bone_positions[i].y);
  if (top < bottom) return {0.22f, 0.08f};  // no vertices: the default's proportions
  return {std::clamp(top - head.y, 0.05f, 1.0f), std::clamp(feet - bottom, 0.0f, 0.5f)};
}

// The frame is drawn upside down (y flipped in clip space, so the winding of front faces turns
// clockwise): GL's rows then come out of ReadPixels top-down, as images want them, with no copy.
// present() flips it back in the blit to the window.
glm::mat4 flipped(const glm::mat4& m) { return glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, -1.0f, 1.0f)) * m; }

// The texture's colour (linear, as sampling an sRGB texture returns it) when every texel is the
// same, else nothing.
std::optional<glm::vec4> constant_color(const AvatarTexture& t) {
  const size_t n = static_cast<size_t>(t.width) * t.height;
  if (n == 0 || t.rgba.size() < 4 * n) return std::nullopt;
  for (size_t i = 1; i < n; ++i)
    if (std::memcmp(&t.rgba[4 * i], &t.rgba[0], 4) != 0) return std::nullopt;
  auto linear = [](uint8_t v) {
    const float c = v / 255.0f;
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
  };
  return glm::vec4(linear(t.rgba[0]), linear(t.rgba[1]), linear(t.rgba[2]), t.rgba[3] / 255.0f);
}

}  // namespace

Renderer::Renderer(GlContext& ctx, const Avatar& avatar, int width, int height, const SceneOptions& scene)
    : ctx_(ctx), gl_(ctx.gl()), avatar_(avatar), scene_(scene), width_(width), height_(height),
      camera_(scene.framing, scene.follow, scene.shot == SceneOptions::Shot::Full), gpu_(std::make_unique<Gpu>()) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw InputError("render size", std::to_string(width) + "x" + std::to_string(height) + " is out of range");
  const auto [above_head, below_feet] = rest_extent(avatar_);
  camera_.set_extent(above_head, below_feet);
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  bool any_toon = false;
  for (const AvatarMaterial& m : avatar_.materials) any_toon |= m.toon;
  for (int textured = 0; textured < 2; ++textured)
    for (int mask = 0; mask < 2; ++mask)
      for (int toon = 0; toon < (any_toon ? 2 : 1); ++toon) {
        const std::string defines = std::string(textured ? "#define TEXTURED\n" : "") + (mask ? "#define ALPHA_MASK\n" : "") +
                                    (toon ? "#define TOON\n" : "");
        AvatarProgram& a = g.avatar[textured][mask][toon];
        a.prog = build_program(gl, kAvatarVertexShader, kAvatarFragmentShader, "avatar", nullptr, defines);
        a.u.find(gl, a.prog);
      }
  g.feedback_prog = build_program(gl, kAvatarVertexShader, kAvatarFragmentShader, "avatar feedback", "v_world");
  g.ground_prog = build_program(gl, kGroundVertexShader, kGroundFragmentShader, "ground");
  g.shadow_prog = build_program(gl, kShadowVertexShader, kShadowFragmentShader, "contact shadow");
  g.overlay_prog = build_program(gl, kOverlayVertexShader, kOverlayFragmentShader, "overlay");
  g.feedback_u.find(gl, g.feedback_prog);

  // Meshes (the vertex buffers of meshes with morph targets are rewritten as the face moves).
  g.has_face = avatar_.has_face();
  int joint_base = 0;
  std::vector<int> skin_base(avatar_.skins.size());
  for (size_t s = 0; s < avatar_.skins.size(); ++s) {
    skin_base[s] = joint_base;
    joint_base += static_cast<int>(avatar_.skins[s].joints.size());
  }
  for (const AvatarMesh& m : avatar_.meshes) {
    MeshGpu mg;
    mg.vertex_count = static_cast<GLsizei>(m.vertices.size());
    mg.joint_base = m.skin >= 0 ? skin_base[m.skin] : 0;
    gl.GenVertexArrays(1, &mg.vao);
    gl.BindVertexArray(mg.vao);
    gl.GenBuffers(1, &mg.vbo);
    gl.BindBuffer(GL_ARRAY_BUFFER, mg.vbo);
    gl.BufferData(GL_ARRAY_BUFFER, m.vertices.size() * sizeof(AvatarVertex), m.vertices.data(),
                  g.has_face && !m.morphs.empty() ? GL_DYNAMIC_DRAW : GL_STATIC_DRAW);
    gl.GenBuffers(1, &mg.ebo);
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, mg.ebo);
    gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, m.indices.size() * sizeof(uint32_t), m.indices.data(), GL_STATIC_DRAW);
    const GLsizei stride = sizeof(AvatarVertex);
    auto attr = [&](GLuint loc, GLint n, size_t off) {
      gl.EnableVertexAttribArray(loc);
      gl.VertexAttribPointer(loc, n, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(off));
    };
    attr(0, 3, offsetof(AvatarVertex, position));
    attr(1, 3, offsetof(AvatarVertex, normal));
    attr(2, 2, offsetof(AvatarVertex, uv));
    attr(3, 4, offsetof(AvatarVertex, color));
    gl.EnableVertexAttribArray(4);
    gl.VertexAttribIPointer(4, 4, GL_UNSIGNED_SHORT, stride, reinterpret_cast<void*>(offsetof(AvatarVertex, joints)));
    attr(5, 4, offsetof(AvatarVertex, weights));
    g.meshes.push_back(mg);
  }
  gl.BindVertexArray(0);

  // Textures (sRGB storage so sampling returns linear colour).
  auto upload = [&](int w, int h, const uint8_t* rgba) {
    GLuint t;
    gl.GenTextures(1, &t);
    gl.BindTexture(GL_TEXTURE_2D, t);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_SRGB8_ALPHA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    gl.GenerateMipmap(GL_TEXTURE_2D);
    // Bilinear within the nearest mip level: trilinear filtering doubles the texture cost of a
    // frame on a software rasterizer, and an avatar facing the camera rarely shows the seam.
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    return t;
  };
  const uint8_t white[4] = {255, 255, 255, 255};
  g.white = upload(1, 1, white);
  for (const AvatarTexture& t : avatar_.textures) g.textures.push_back(upload(t.width, t.height, t.rgba.data()));
  for (const AvatarMaterial& mat : avatar_.materials) {
    MaterialGpu mg;
    mg.color = mat.base_color;
    mg.shade = mat.shade_color;
    // The shade is multiplied by its own texture; one that is the base texture (as MToon files
    // usually set it) reuses the base sample, and any other is drawn as the base texture.
    const bool shade_tex = mat.toon && mat.shade_texture >= 0 && mat.shade_texture < static_cast<int>(avatar_.textures.size());
    if (mat.texture >= 0 && mat.texture < static_cast<int>(avatar_.textures.size())) {
      if (const auto c = constant_color(avatar_.textures[mat.texture])) {
        mg.color *= *c;
        if (shade_tex) mg.shade *= glm::vec3(*c);
      } else {
        mg.texture = g.textures[mat.texture];
        mg.shade_textured = shade_tex;
      }
    }
    g.materials.push_back(mg);
  }

  // Joint matrices live in a texture buffer.
  g.joint_data.resize(static_cast<size_t>(std::max(joint_base, 1)) * 16);
  gl.GenBuffers(1, &g.joint_buffer);
  gl.BindBuffer(GL_TEXTURE_BUFFER, g.joint_buffer);
  gl.BufferData(GL_TEXTURE_BUFFER, g.joint_data.size() * sizeof(float), nullptr, GL_DYNAMIC_DRAW);
  gl.GenTextures(1, &g.joint_texture);
  gl.BindTexture(GL_TEXTURE_BUFFER, g.joint_texture);
  gl.TexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, g.joint_buffer);

  // Ground: a disc of rings around the avatar, recentred each frame. The inner 1.5 m is flat
  // colour; the rings out to 5 m carry the fade (the shader has faded the floor out by then).
  std::vector<float> disc;
  {
    constexpr int kSegments = 48;
    const float radii[] = {0.0f, 1.5f, 1.9f, 2.3f, 2.7f, 3.1f, 3.5f, 3.9f, 4.3f, 4.7f, 5.0f};
    auto at = [&](float r, int s) {
      const float a = glm::two_pi<float>() * s / kSegments;
      disc.push_back(r * std::cos(a));
      disc.push_back(r * std::sin(a));
    };
    for (size_t i = 0; i + 1 < std::size(radii); ++i)
      for (int s = 0; s < kSegments; ++s) {
        at(radii[i], s), at(radii[i + 1], s + 1), at(radii[i + 1], s);
        if (i > 0) at(radii[i], s), at(radii[i], s + 1), at(radii[i + 1], s + 1);
      }
  }
  g.ground_vertices = static_cast<GLsizei>(disc.size() / 2);
  gl.GenVertexArrays(1, &g.ground_vao);
  gl.BindVertexArray(g.ground_vao);
  gl.GenBuffers(1, &g.ground_vbo);
  gl.BindBuffer(GL_ARRAY_BUFFER, g.ground_vbo);
  gl.BufferData(GL_ARRAY_BUFFER, disc.size() * sizeof(float), disc.data(), GL_STATIC_DRAW);
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);

  // Contact shadow: one unit quad, placed per blob by the shader.
  const float quad[] = {-1, -1, 1, -1, 1, 1, -1, -1, 1, 1, -1, 1};
  gl.GenVertexArrays(1, &g.shadow_vao);
  gl.BindVertexArray(g.shadow_vao);
  gl.GenBuffers(1, &g.shadow_vbo);
  gl.BindBuffer(GL_ARRAY_BUFFER, g.shadow_vbo);
  gl.BufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STATIC_DRAW);
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);

  gl.GenVertexArrays(1, &g.overlay_vao);
  gl.BindVertexArray(g.overlay_vao);
  gl.GenBuffers(1, &g.overlay_vbo);
  gl.BindBuffer(GL_ARRAY_BUFFER, g.overlay_vbo);
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(TextVertex), reinterpret_cast<void*>(offsetof(TextVertex, x)));
  gl.EnableVertexAttribArray(1);
  gl.VertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(TextVertex), reinterpret_cast<void*>(offsetof(TextVertex, r)));
  gl.BindVertexArray(0);

  create_targets();
  check_gl(gl, "renderer setup");
}

Renderer::~Renderer() {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  destroy_targets();
  for (auto& m : g.meshes) {
    gl.DeleteVertexArrays(1, &m.vao);
    gl.DeleteBuffers(1, &m.vbo);
    gl.DeleteBuffers(1, &m.ebo);
  }
  for (GLuint t : g.textures) gl.DeleteTextures(1, &t);
  gl.DeleteTextures(1, &g.white);
  gl.DeleteTextures(1, &g.joint_texture);
  gl.DeleteBuffers(1, &g.joint_buffer);
  gl.DeleteVertexArrays(1, &g.ground_vao);
  gl.DeleteBuffers(1, &g.ground_vbo);
  gl.DeleteVertexArrays(1, &g.shadow_vao);
  gl.DeleteBuffers(1, &g.shadow_vbo);
  gl.DeleteVertexArrays(1, &g.overlay_vao);
  gl.DeleteBuffers(1, &g.overlay_vbo);
  for (auto& plane : g.avatar)
    for (auto& row : plane)
      for (AvatarProgram& a : row)
        if (a.prog) gl.DeleteProgram(a.prog);
  for (GLuint p : {g.feedback_prog, g.ground_prog, g.shadow_prog, g.overlay_prog}) gl.DeleteProgram(p);
}

void Renderer::create_targets() {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  auto renderbuffer = [&](GLenum format, int samples) {
    GLuint rb;
    gl.GenRenderbuffers(1, &rb);
    gl.BindRenderbuffer(GL_RENDERBUFFER, rb);
    gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, samples, format, width_, height_);
    return rb;
  };
  auto framebuffer = [&](GLuint color, GLuint depth) {
    GLuint fb;
    gl.GenFramebuffers(1, &fb);
    gl.BindFramebuffer(GL_FRAMEBUFFER, fb);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    if (depth) gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RuntimeError("OpenGL: offscreen framebuffer is incomplete");
    return fb;
  };
  GLint max_samples = 0;
  gl.GetIntegerv(GL_MAX_SAMPLES, &max_samples);
  const int samples = std::min(scene_.msaa, static_cast<int>(max_samples));
  if (samples > 1) {
    g.ms_color = renderbuffer(GL_RGBA8, samples);
    g.ms_depth = renderbuffer(GL_DEPTH_COMPONENT24, samples);
    g.ms_fbo = framebuffer(g.ms_color, g.ms_depth);
    g.color = renderbuffer(GL_RGBA8, 0);
    g.fbo = framebuffer(g.color, 0);
  } else {
    g.color = renderbuffer(GL_RGBA8, 0);
    g.depth = renderbuffer(GL_DEPTH_COMPONENT24, 0);
    g.fbo = framebuffer(g.color, g.depth);
  }
}

void Renderer::destroy_targets() {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  for (GLuint* fb : {&g.ms_fbo, &g.fbo})
    if (*fb) gl.DeleteFramebuffers(1, fb), *fb = 0;
  for (GLuint* rb : {&g.ms_color, &g.ms_depth, &g.color, &g.depth})
    if (*rb) gl.DeleteRenderbuffers(1, rb), *rb = 0;
}

void Renderer::resize(int width, int height) {
  if (width == width_ && height == height_) return;
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw InputError("render size", std::to_string(width) + "x" + std::to_string(height) + " is out of range");
  destroy_targets();
  width_ = width;
  height_ = height;
  create_targets();
}

void Renderer::upload_joints() {
  Gpu& g = *gpu_;
  size_t k = 0;
  for (const auto& skin : posed_.skin_matrices)
    for (const glm::mat4& m : skin) {
      std::memcpy(&g.joint_data[k], glm::value_ptr(m), 16 * sizeof(float));
      k += 16;
    }
  gl_.BindBuffer(GL_TEXTURE_BUFFER, g.joint_buffer);
  gl_.BufferSubData(GL_TEXTURE_BUFFER, 0, k * sizeof(float), g.joint_data.data());
}

void Renderer::upload_face(const FaceWeights& face) {
  Gpu& g = *gpu_;
  if (!g.has_face) return;
  face_morph_weights(avatar_, face, g.wanted_morphs);
  g.uploaded_morphs.resize(avatar_.meshes.size());
  for (size_t i = 0; i < avatar_.meshes.size(); ++i) {
    const AvatarMesh& m = avatar_.meshes[i];
    if (m.morphs.empty()) continue;
    std::vector<float>& had = g.uploaded_morphs[i];
    if (had.empty()) had.assign(m.morphs.size(), 0.0f);  // the buffer starts at bind time
    if (had == g.wanted_morphs[i]) continue;
    apply_morphs(m, g.wanted_morphs[i], g.morphed);
    gl_.BindBuffer(GL_ARRAY_BUFFER, g.meshes[i].vbo);
    gl_.BufferSubData(GL_ARRAY_BUFFER, 0, g.morphed.size() * sizeof(AvatarVertex), g.morphed.data());
    had = g.wanted_morphs[i];
  }
}

void Renderer::draw(const Pose& pose, double dt, const FaceWeights& face) {
  if (pose.rotations.size() != static_cast<size_t>(kCanonicalBones))
    throw InputError("pose", "has " + std::to_string(pose.rotations.size()) + " rotations, expected " +
                                 std::to_string(kCanonicalBones));
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  pose_avatar(avatar_, pose, posed_, &face);
  camera_view_ = camera_.update(posed_.bone_positions, dt, static_cast<float>(width_) / height_);
  upload_joints();
  upload_face(face);

  gl.BindFramebuffer(GL_FRAMEBUFFER, g.ms_fbo ? g.ms_fbo : g.fbo);
  gl.Viewport(0, 0, width_, height_);
  const glm::vec4 bg = scene_.background;
  gl.ClearColor(bg.r, bg.g, bg.b, scene_.transparent ? 0.0f : bg.a);
  gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_LEQUAL);
  gl.FrontFace(GL_CW);  // the frame is upside down (see flipped())
  gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);

  draw_avatar(false);
  draw_ground();
  draw_avatar(true);
  g.resolved = false;
}

void Renderer::draw_avatar(bool blended) {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  const glm::mat4 vp = flipped(camera_view_.proj * camera_view_.view);
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_BUFFER, g.joint_texture);
  gl.ActiveTexture(GL_TEXTURE0);
  if (blended) {
    gl.Enable(GL_BLEND);
    gl.DepthMask(GL_FALSE);
  }
  const AvatarProgram* current = nullptr;
  for (size_t i = 0; i < avatar_.meshes.size(); ++i) {
    const AvatarMesh& m = avatar_.meshes[i];
    const MeshGpu& mg = g.meshes[i];
    gl.BindVertexArray(mg.vao);
    const glm::mat4 model = m.skin >= 0 ? glm::mat4(1.0f)
                            : m.node >= 0 ? posed_.node_world[m.node]
                                          : glm::mat4_cast(avatar_.orientation);
    for (const AvatarPrimitive& p : m.primitives) {
      const AvatarMaterial& mat = avatar_.materials[p.material];
      if ((mat.alpha == AvatarMaterial::Alpha::Blend) != blended) continue;
      const MaterialGpu& mgpu = g.materials[p.material];
      const AvatarProgram& prog = g.avatar[mgpu.texture != 0][mat.alpha == AvatarMaterial::Alpha::Mask][mat.toon ? 1 : 0];
      const Uniforms& u = prog.u;
      if (&prog != current) {
        current = &prog;
        gl.UseProgram(prog.prog);
        gl.UniformMatrix4fv(u.view_proj, 1, GL_FALSE, glm::value_ptr(vp));
        gl.Uniform3f(u.eye, camera_view_.eye.x, camera_view_.eye.y, camera_view_.eye.z);
        gl.Uniform1i(u.joint_matrices, 1);
        gl.Uniform1i(u.texture, 0);
      }
      gl.Uniform1i(u.skinned, m.skin >= 0 ? 1 : 0);
      gl.Uniform1i(u.joint_base, mg.joint_base);
      gl.UniformMatrix4fv(u.model, 1, GL_FALSE, glm::value_ptr(model));
      if (mat.double_sided) gl.Disable(GL_CULL_FACE);
      else gl.Enable(GL_CULL_FACE);
      gl.Uniform4f(u.base_color, mgpu.color.r, mgpu.color.g, mgpu.color.b, mgpu.color.a);
      if (mat.toon) {
        gl.Uniform3f(u.shade_color, mgpu.shade.r, mgpu.shade.g, mgpu.shade.b);
        gl.Uniform1i(u.shade_textured, mgpu.shade_textured ? 1 : 0);
        gl.Uniform2f(u.shading, mat.shade_shift, mat.shade_toony);
      }
      gl.Uniform1i(u.alpha_mode, static_cast<int>(mat.alpha));
      gl.Uniform1f(u.alpha_cutoff, mat.alpha_cutoff);
      gl.BindTexture(GL_TEXTURE_2D, mgpu.texture ? mgpu.texture : g.white);
      gl.DrawElements(GL_TRIANGLES, p.index_count, GL_UNSIGNED_INT,
                      reinterpret_cast<void*>(static_cast<size_t>(p.first_index) * sizeof(uint32_t)));
    }
  }
  gl.Disable(GL_CULL_FACE);
  gl.Disable(GL_BLEND);
  gl.DepthMask(GL_TRUE);
  gl.BindVertexArray(0);
}

void Renderer::draw_ground() {
  if (!scene_.ground && !scene_.transparent) return;
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  const glm::mat4 vp = flipped(camera_view_.proj * camera_view_.view);
  const glm::vec3 hips = posed_.bone_positions[0];
  const bool show = scene_.ground && !scene_.transparent;
  if (show) {
    const GLuint p = g.ground_prog;
    gl.UseProgram(p);
    gl.UniformMatrix4fv(gl.GetUniformLocation(p, "u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
    gl.Uniform2f(gl.GetUniformLocation(p, "u_center"), hips.x, hips.z);
    const glm::vec4 bg = scene_.background;
    gl.Uniform4f(gl.GetUniformLocation(p, "u_background"), bg.r, bg.g, bg.b, bg.a);
    gl.Uniform3f(gl.GetUniformLocation(p, "u_ground_color"), 0.80f, 0.80f, 0.78f);
    // The floor is drawn after the avatar's opaque parts; no offset is needed because feet
    // stand on it rather than in it.
    gl.BindVertexArray(g.ground_vao);
    gl.DrawArrays(GL_TRIANGLES, 0, g.ground_vertices);
  }

  // Contact shadow: blobs drawn over the floor (multiplying its colour) or, with no floor, as
  // black with alpha. Depth-tested so the avatar stays in front, but never written, and pulled
  // towards the camera so the blobs win against the floor they lie on.
  const GLuint p = g.shadow_prog;
  gl.UseProgram(p);
  gl.UniformMatrix4fv(gl.GetUniformLocation(p, "u_view_proj"), 1, GL_FALSE, glm::value_ptr(vp));
  gl.Uniform1i(gl.GetUniformLocation(p, "u_show_ground"), show ? 1 : 0);
  const GLint blob_loc = gl.GetUniformLocation(p, "u_blob");
  gl.Enable(GL_BLEND);
  if (show) gl.BlendFuncSeparate(GL_ZERO, GL_SRC_COLOR, GL_ZERO, GL_ONE);
  gl.DepthMask(GL_FALSE);
  gl.Enable(GL_POLYGON_OFFSET_FILL);
  gl.PolygonOffset(-1.0f, -4.0f);
  gl.BindVertexArray(g.shadow_vao);
  for (const Blob& b : kBlobs) {
    const int bone = bone_index(b.bone);
    if (bone < 0) continue;
    const glm::vec3 pos = posed_.bone_positions[bone];
    const float lift = b.radius > 0.15f ? std::max(0.0f, pos.y - 0.75f) : pos.y;  // hips: body shadow
    gl.Uniform4f(blob_loc, pos.x, lift, pos.z, b.radius);
    gl.DrawArrays(GL_TRIANGLES, 0, 6);
  }
  gl.BindVertexArray(0);
  gl.Disable(GL_POLYGON_OFFSET_FILL);
  gl.DepthMask(GL_TRUE);
  gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  gl.Disable(GL_BLEND);
}

void Renderer::draw_text(const std::string& text, float x, float y, float scale, const glm::vec4& color) {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  std::vector<TextVertex> verts = text_triangles(text, x, y, scale, color, true);
  if (verts.empty()) return;
  gl.BindFramebuffer(GL_FRAMEBUFFER, g.ms_fbo ? g.ms_fbo : g.fbo);
  gl.Viewport(0, 0, width_, height_);
  gl.Disable(GL_DEPTH_TEST);
  gl.Enable(GL_BLEND);
  gl.UseProgram(g.overlay_prog);
  gl.Uniform2f(gl.GetUniformLocation(g.overlay_prog, "u_viewport"), static_cast<float>(width_),
               static_cast<float>(height_));
  gl.BindVertexArray(g.overlay_vao);
  gl.BindBuffer(GL_ARRAY_BUFFER, g.overlay_vbo);
  gl.BufferData(GL_ARRAY_BUFFER, verts.size() * sizeof(TextVertex), verts.data(), GL_STREAM_DRAW);
  gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(verts.size()));
  gl.BindVertexArray(0);
  gl.Disable(GL_BLEND);
  gl.Enable(GL_DEPTH_TEST);
  g.resolved = false;
}

void Renderer::resolve() {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  if (g.ms_fbo && !g.resolved) {
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, g.ms_fbo);
    gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, g.fbo);
    gl.BlitFramebuffer(0, 0, width_, height_, 0, 0, width_, height_, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  g.resolved = true;
}

void Renderer::read_rgba(std::vector<uint8_t>& out) {
  const GlApi& gl = gl_;
  resolve();
  const size_t row = static_cast<size_t>(width_) * 4;
  out.resize(row * height_);
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->fbo);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  // GL's rows run bottom-up and the frame is drawn upside down: these rows are top-down.
  gl.ReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, out.data());
  check_gl(gl, "read back");
}

void Renderer::present(int fb_width, int fb_height) {
  const GlApi& gl = gl_;
  resolve();
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, gpu_->fbo);
  gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  // Flipped back: the frame is drawn upside down.
  gl.BlitFramebuffer(0, 0, width_, height_, 0, fb_height, fb_width, 0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
}

std::vector<glm::vec3> Renderer::gpu_skinned_positions(const Pose& pose, int mesh, const FaceWeights& face) {
  const GlApi& gl = gl_;
  Gpu& g = *gpu_;
  pose_avatar(avatar_, pose, posed_, &face);
  upload_joints();
  upload_face(face);
  const AvatarMesh& m = avatar_.meshes.at(mesh);
  const MeshGpu& mg = g.meshes[mesh];
  GLuint out_buf;
  gl.GenBuffers(1, &out_buf);
  gl.BindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, out_buf);
  gl.BufferData(GL_TRANSFORM_FEEDBACK_BUFFER, m.vertices.size() * sizeof(glm::vec3), nullptr, GL_STATIC_READ);
  gl.BindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, out_buf);
  gl.UseProgram(g.feedback_prog);
  const Uniforms& u = g.feedback_u;
  const glm::mat4 id(1.0f);
  gl.UniformMatrix4fv(u.view_proj, 1, GL_FALSE, glm::value_ptr(id));
  const glm::mat4 model = m.node >= 0 ? posed_.node_world[m.node] : glm::mat4_cast(avatar_.orientation);
  gl.UniformMatrix4fv(u.model, 1, GL_FALSE, glm::value_ptr(model));
  gl.Uniform1i(u.skinned, m.skin >= 0 ? 1 : 0);
  gl.Uniform1i(u.joint_base, mg.joint_base);
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_BUFFER, g.joint_texture);
  gl.Uniform1i(u.joint_matrices, 1);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.Enable(GL_RASTERIZER_DISCARD);
  gl.BindVertexArray(mg.vao);
  gl.BeginTransformFeedback(GL_POINTS);
  gl.DrawArrays(GL_POINTS, 0, mg.vertex_count);
  gl.EndTransformFeedback();
  gl.BindVertexArray(0);
  gl.Disable(GL_RASTERIZER_DISCARD);
  std::vector<glm::vec3> out(m.vertices.size());
  gl.GetBufferSubData(GL_TRANSFORM_FEEDBACK_BUFFER, 0, out.size() * sizeof(glm::vec3), out.data());
  gl.DeleteBuffers(1, &out_buf);
  check_gl(gl, "transform feedback");
  return out;
}

}  // namespace motus::render
