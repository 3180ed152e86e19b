// GLSL 330 core sources for the avatar, the ground, its contact shadow and the 2D overlay, and
// program building.
#pragma once
#include <string>

#include "runtime/render/gl_api.h"

namespace motus::render {

extern const char* const kAvatarVertexShader;
extern const char* const kAvatarFragmentShader;
extern const char* const kGroundVertexShader;
extern const char* const kGroundFragmentShader;
extern const char* const kShadowVertexShader;
extern const char* const kShadowFragmentShader;
extern const char* const kOverlayVertexShader;
extern const char* const kOverlayFragmentShader;

// Compiles and links; throws RuntimeError with the driver's log. `feedback_varying`, when set,
// is captured by transform feedback (the skinning test reads the GPU's skinned positions).
// `defines` ("#define NAME\n" lines) select a variant of the sources.
GLuint build_program(const GlApi& gl, const char* vs, const char* fs, const char* what,
                     const char* feedback_varying = nullptr, const std::string& defines = "");

}  // namespace motus::render
