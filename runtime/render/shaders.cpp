#include "runtime/render/shaders.h"

#include <vector>

#include "runtime/error.h"

namespace motus::render {

// Linear blend skinning with joint matrices fetched from a texture buffer (4 texels per matrix),
// so avatars with hundreds of joints (VRM hair and cloth bones) need no uniform-array limit.
const char* const kAvatarVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_color;
layout(location = 4) in uvec4 a_joints;
layout(location = 5) in vec4 a_weights;
uniform samplerBuffer u_joint_matrices;
uniform int u_joint_base;
uniform int u_skinned;
uniform mat4 u_model;
uniform mat4 u_view_proj;
out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_color;
mat4 joint_matrix(uint j) {
  int base = 4 * (u_joint_base + int(j));
  return mat4(texelFetch(u_joint_matrices, base), texelFetch(u_joint_matrices, base + 1),
              texelFetch(u_joint_matrices, base + 2), texelFetch(u_joint_matrices, base + 3));
}
void main() {
  mat4 m = u_model;
  if (u_skinned != 0) {
    m = a_weights.x * joint_matrix(a_joints.x) + a_weights.y * joint_matrix(a_joints.y) +
        a_weights.z * joint_matrix(a_joints.z) + a_weights.w * joint_matrix(a_joints.w);
  }
  vec4 world = m * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(m) * a_normal;
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = u_view_proj * world;
}
)";

// Soft studio lighting: a sky/ground hemisphere, a wrapped key light, a cool fill from the other
// side and a rim from behind; shading in linear light, written out as sRGB. Compiled in variants
// (TEXTURED, ALPHA_MASK): on a software rasterizer a texture fetch of a 1x1 white texture costs
// as much as the lighting, and a shader that can discard loses the early depth test for every
// opaque fragment. Integer powers are multiplications: pow() is exp2(log2()) per pixel there.
const char* const kAvatarFragmentShader = R"(#version 330 core
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;
uniform sampler2D u_texture;
uniform vec4 u_base_color;
uniform int u_alpha_mode;   // 0 opaque, 1 mask, 2 blend
uniform float u_alpha_cutoff;
uniform vec3 u_eye;
uniform vec3 u_shade_color;   // TOON: linear
uniform int u_shade_textured; // TOON: the shade colour is multiplied by the texture too
uniform vec2 u_shading;       // TOON: MToon's shift and toony factors
out vec4 frag;
void main() {
  vec4 base = u_base_color * v_color;
#ifdef TEXTURED
  vec4 tex = texture(u_texture, v_uv);
  base *= tex;
#endif
#ifdef ALPHA_MASK
  if (base.a < u_alpha_cutoff) discard;
#endif
  vec3 n = normalize(v_normal);
  vec3 view = normalize(u_eye - v_world);
  if (!gl_FrontFacing) n = -n;
  vec3 key = normalize(vec3(-0.45, 0.75, 0.55));  // constants: folded by the compiler
#ifdef TOON
  // MToon: the lit colour where the key light falls, the shade colour away from it, with the
  // step's position (shift) and hardness (toony) from the material; a little sky light and rim.
  vec3 shade = u_shade_color * v_color.rgb;
#ifdef TEXTURED
  if (u_shade_textured != 0) shade *= tex.rgb;
#endif
  float lo = -1.0 + u_shading.y, hi = 1.0 - u_shading.y;
  float t = clamp((dot(n, key) + u_shading.x - lo) / max(hi - lo, 1e-4), 0.0, 1.0);
  float edge = 1.0 - max(dot(n, view), 0.0);
  vec3 color = mix(shade, base.rgb, t) * (0.88 + 0.12 * (0.5 + 0.5 * n.y)) + edge * edge * edge * vec3(0.10, 0.11, 0.13);
#else
  vec3 fill = normalize(vec3(0.6, 0.3, 0.5));
  vec3 rim = normalize(vec3(0.2, 0.5, -0.9));
  float hemi = 0.5 + 0.5 * n.y;
  vec3 ambient = mix(vec3(0.22, 0.20, 0.19), vec3(0.42, 0.45, 0.50), hemi);
  const float wrap = 0.35;
  float kd = max((dot(n, key) + wrap) / (1.0 + wrap), 0.0);
  float fd = max((dot(n, fill) + wrap) / (1.0 + wrap), 0.0);
  float edge = 1.0 - max(dot(n, view), 0.0);
  float rd = edge * edge * edge * max(dot(n, rim) + 0.5, 0.0);
  vec3 h = normalize(key + view);
  float s = max(dot(n, h), 0.0);
  s *= s; s *= s; s *= s; s *= s; s *= s;  // s^32
  float spec = s * 0.06;
  vec3 light = ambient + kd * vec3(1.0, 0.96, 0.90) * 0.95 + fd * vec3(0.55, 0.62, 0.75) * 0.30;
  vec3 color = base.rgb * light + vec3(spec) + rd * vec3(0.35, 0.38, 0.45);
  color = color / (1.0 + 0.15 * color);  // gentle shoulder instead of clipping
#endif
  // c^(1/2.2) from two square roots (a fit within half an 8-bit step over 0..1).
  vec3 c = clamp(color, 0.0, 1.0);
  vec3 r = sqrt(c);
  frag = vec4(1.00818 * r - 0.07982 * c + 0.06973 * sqrt(r), u_alpha_mode == 2 ? base.a : 1.0);
}
)";

// The ground is a disc of rings around the hips; its fade into the background is worked out per
// vertex (the ground and background colours are close, so the rings' linear steps are invisible)
// and the fragment shader only passes the colour on.
const char* const kGroundVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_xz;
uniform mat4 u_view_proj;
uniform vec2 u_center;
uniform vec4 u_background;   // sRGB
uniform vec3 u_ground_color; // sRGB
out vec4 v_color;
void main() {
  vec2 xz = a_xz + u_center;
  float fade = smoothstep(1.5, 5.0, length(a_xz));
  v_color = vec4(mix(u_ground_color, u_background.rgb, fade), 1.0);
  gl_Position = u_view_proj * vec4(xz.x, 0.0, xz.y, 1.0);
}
)";

const char* const kGroundFragmentShader = R"(#version 330 core
in vec4 v_color;
out vec4 frag;
void main() { frag = v_color; }
)";

// One blob of contact shadow under a body part, on a quad just big enough for it: it fades and
// widens as the part lifts off the floor. On the visible ground it multiplies the floor's colour;
// over a transparent background it is black with the shadow as alpha.
const char* const kShadowVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_corner;  // -1..1
uniform mat4 u_view_proj;
uniform vec4 u_blob;                    // x, height above ground, z, radius
out vec2 v_d;                           // offset from the blob's centre in units of its radius
const float kReach = 1.4;               // exp(-2.5 * 1.4^2) < 1 %: the quad's edge is invisible
void main() {
  float h = max(u_blob.y, 0.0);
  float r = u_blob.w * (1.0 + 1.5 * h);
  v_d = a_corner * kReach;
  vec2 xz = u_blob.xz + a_corner * (kReach * r);
  gl_Position = u_view_proj * vec4(xz.x, 0.0, xz.y, 1.0);
}
)";

const char* const kShadowFragmentShader = R"(#version 330 core
in vec2 v_d;
uniform vec4 u_blob;
uniform int u_show_ground;
out vec4 frag;
void main() {
  float h = max(u_blob.y, 0.0);
  float shadow = 0.55 * exp(-h * 3.0) * exp(-2.5 * dot(v_d, v_d));
  frag = u_show_ground != 0 ? vec4(vec3(1.0 - 0.8 * shadow), 1.0) : vec4(0.0, 0.0, 0.0, 0.8 * shadow);
}
)";

const char* const kOverlayVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_pos;   // pixels, origin top-left
layout(location = 1) in vec4 a_color;
uniform vec2 u_viewport;
out vec4 v_color;
void main() {
  v_color = a_color;
  // The renderer's frame is upside down in GL (so ReadPixels rows come out top-down): y = 0 is
  // the bottom of clip space.
  gl_Position = vec4(a_pos.x / u_viewport.x * 2.0 - 1.0, a_pos.y / u_viewport.y * 2.0 - 1.0, 0.0, 1.0);
}
)";

const char* const kOverlayFragmentShader = R"(#version 330 core
in vec4 v_color;
out vec4 frag;
void main() { frag = v_color; }
)";

namespace {

// `defines` ("#define X\n" lines) go right after the #version line, which must come first.
GLuint compile(const GlApi& gl, GLenum type, const char* src, const char* what, const std::string& defines) {
  std::string text(src);
  if (!defines.empty()) {
    const size_t eol = text.find('\n');
    text.insert(eol == std::string::npos ? text.size() : eol + 1, defines);
  }
  const char* source = text.c_str();
  GLuint s = gl.CreateShader(type);
  gl.ShaderSource(s, 1, &source, nullptr);
  gl.CompileShader(s);
  GLint ok = 0;
  gl.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    std::vector<char> log(4096);
    gl.GetShaderInfoLog(s, static_cast<GLsizei>(log.size()), nullptr, log.data());
    gl.DeleteShader(s);
    throw RuntimeError(std::string("shader ") + what + ": " + log.data());
  }
  return s;
}

}  // namespace

GLuint build_program(const GlApi& gl, const char* vs, const char* fs, const char* what,
                     const char* feedback_varying, const std::string& defines) {
  GLuint v = compile(gl, GL_VERTEX_SHADER, vs, what, defines);
  GLuint f = compile(gl, GL_FRAGMENT_SHADER, fs, what, defines);
  GLuint p = gl.CreateProgram();
  gl.AttachShader(p, v);
  gl.AttachShader(p, f);
  if (feedback_varying) gl.TransformFeedbackVaryings(p, 1, &feedback_varying, GL_INTERLEAVED_ATTRIBS);
  gl.LinkProgram(p);
  gl.DeleteShader(v);
  gl.DeleteShader(f);
  GLint ok = 0;
  gl.GetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    std::vector<char> log(4096);
    gl.GetProgramInfoLog(p, static_cast<GLsizei>(log.size()), nullptr, log.data());
    gl.DeleteProgram(p);
    throw RuntimeError(std::string("program ") + what + ": " + log.data());
  }
  return p;
}

}  // namespace motus::render
