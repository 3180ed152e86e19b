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
// side and a rim from behind; shading in linear light, written out as sRGB.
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
out vec4 frag;
void main() {
  vec4 base = u_base_color * v_color * texture(u_texture, v_uv);
  if (u_alpha_mode == 1 && base.a < u_alpha_cutoff) discard;
  vec3 n = normalize(v_normal);
  vec3 view = normalize(u_eye - v_world);
  if (!gl_FrontFacing) n = -n;
  vec3 key = normalize(vec3(-0.45, 0.75, 0.55));
  vec3 fill = normalize(vec3(0.6, 0.3, 0.5));
  vec3 rim = normalize(vec3(0.2, 0.5, -0.9));
  float hemi = 0.5 + 0.5 * n.y;
  vec3 ambient = mix(vec3(0.22, 0.20, 0.19), vec3(0.42, 0.45, 0.50), hemi);
  float wrap = 0.35;
  float kd = max((dot(n, key) + wrap) / (1.0 + wrap), 0.0);
  float fd = max((dot(n, fill) + wrap) / (1.0 + wrap), 0.0);
  float rd = pow(1.0 - max(dot(n, view), 0.0), 3.0) * max(dot(n, rim) + 0.5, 0.0);
  vec3 h = normalize(key + view);
  float spec = pow(max(dot(n, h), 0.0), 32.0) * 0.06;
  vec3 light = ambient + kd * vec3(1.0, 0.96, 0.90) * 0.95 + fd * vec3(0.55, 0.62, 0.75) * 0.30;
  vec3 color = base.rgb * light + vec3(spec) + rd * vec3(0.35, 0.38, 0.45);
  color = color / (1.0 + 0.15 * color);  // gentle shoulder instead of clipping
  frag = vec4(pow(clamp(color, 0.0, 1.0), vec3(1.0 / 2.2)), u_alpha_mode == 2 ? base.a : 1.0);
}
)";

const char* const kGroundVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_xz;
uniform mat4 u_view_proj;
uniform vec2 u_center;
out vec2 v_xz;
void main() {
  v_xz = a_xz + u_center;
  gl_Position = u_view_proj * vec4(v_xz.x, 0.0, v_xz.y, 1.0);
}
)";

// The ground fades into the background with distance; blobs under the feet, legs, hips and
// hands make a soft contact shadow that fades and widens as the part lifts off the floor.
const char* const kGroundFragmentShader = R"(#version 330 core
in vec2 v_xz;
uniform vec2 u_center;
uniform vec4 u_background;   // sRGB
uniform vec3 u_ground_color; // sRGB
uniform int u_show_ground;
uniform int u_blob_count;
uniform vec4 u_blobs[16];    // x, height above ground, z, radius
out vec4 frag;
void main() {
  float light = 1.0;
  // Blobs only reach ~1.5 m from the hips; skipping the loop elsewhere keeps llvmpipe fast.
  int blobs = length(v_xz - u_center) < 1.5 ? u_blob_count : 0;
  for (int i = 0; i < blobs; ++i) {
    vec4 b = u_blobs[i];
    float h = max(b.y, 0.0);
    float r = b.w * (1.0 + 1.5 * h);
    float d = length(v_xz - b.xz) / r;
    float strength = 0.55 * exp(-h * 3.0);
    light *= 1.0 - strength * exp(-2.5 * d * d);
  }
  float shadow = 1.0 - light;
  if (u_show_ground == 0) {
    frag = vec4(0.0, 0.0, 0.0, shadow * 0.8);
    return;
  }
  float dist = length(v_xz - u_center);
  float fade = smoothstep(1.5, 5.0, dist);
  vec3 ground = u_ground_color * (1.0 - 0.8 * shadow);
  frag = vec4(mix(ground, u_background.rgb, fade), 1.0);
}
)";

const char* const kOverlayVertexShader = R"(#version 330 core
layout(location = 0) in vec2 a_pos;   // pixels, origin top-left
layout(location = 1) in vec4 a_color;
uniform vec2 u_viewport;
out vec4 v_color;
void main() {
  v_color = a_color;
  gl_Position = vec4(a_pos.x / u_viewport.x * 2.0 - 1.0, 1.0 - a_pos.y / u_viewport.y * 2.0, 0.0, 1.0);
}
)";

const char* const kOverlayFragmentShader = R"(#version 330 core
in vec4 v_color;
out vec4 frag;
void main() { frag = v_color; }
)";

namespace {

GLuint compile(const GlApi& gl, GLenum type, const char* src, const char* what) {
  GLuint s = gl.CreateShader(type);
  gl.ShaderSource(s, 1, &src, nullptr);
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
                     const char* feedback_varying) {
  GLuint v = compile(gl, GL_VERTEX_SHADER, vs, what);
  GLuint f = compile(gl, GL_FRAGMENT_SHADER, fs, what);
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
