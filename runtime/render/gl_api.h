// The OpenGL 3.3 core entry points the renderer uses, as a table of function pointers loaded
// from the current context's own GetProcAddress (OSMesa or GLFW). Nothing in motus calls a
// `gl*` symbol directly, so libOSMesa and the GLX libGL that GLFW opens can live in one binary
// without their exported gl* symbols shadowing each other.
#pragma once
#include <string>

#include <GL/glcorearb.h>

namespace motus::render {

#define MOTUS_GL_FUNCTIONS(X)                                                               \
  X(PFNGLGETERRORPROC, GetError)                                                            \
  X(PFNGLGETSTRINGPROC, GetString)                                                          \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                                      \
  X(PFNGLCLEARPROC, Clear)                                                                  \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                                        \
  X(PFNGLVIEWPORTPROC, Viewport)                                                            \
  X(PFNGLENABLEPROC, Enable)                                                                \
  X(PFNGLDISABLEPROC, Disable)                                                              \
  X(PFNGLBLENDFUNCSEPARATEPROC, BlendFuncSeparate)                                          \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                                          \
  X(PFNGLDEPTHMASKPROC, DepthMask)                                                          \
  X(PFNGLPOLYGONOFFSETPROC, PolygonOffset)                                                  \
  X(PFNGLCULLFACEPROC, CullFace)                                                            \
  X(PFNGLFRONTFACEPROC, FrontFace)                                                          \
  X(PFNGLFINISHPROC, Finish)                                                                \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                                        \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                                        \
  X(PFNGLDRAWBUFFERPROC, DrawBuffer)                                                        \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                                      \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                                              \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                                              \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                                        \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                                        \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                                        \
  X(PFNGLBUFFERDATAPROC, BufferData)                                                        \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                                                  \
  X(PFNGLGETBUFFERSUBDATAPROC, GetBufferSubData)                                            \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                                  \
  X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                                                \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                                      \
  X(PFNGLVERTEXATTRIBIPOINTERPROC, VertexAttribIPointer)                                    \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)                              \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                                    \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                                                        \
  X(PFNGLCREATESHADERPROC, CreateShader)                                                    \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                                    \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                                  \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                                      \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                                            \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                                    \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                                  \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                                    \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                                      \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                                    \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                                          \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                                  \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                                        \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)                                        \
  X(PFNGLTRANSFORMFEEDBACKVARYINGSPROC, TransformFeedbackVaryings)                          \
  X(PFNGLBEGINTRANSFORMFEEDBACKPROC, BeginTransformFeedback)                                \
  X(PFNGLENDTRANSFORMFEEDBACKPROC, EndTransformFeedback)                                    \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                                        \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                                          \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                                          \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                                          \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                                                          \
  X(PFNGLUNIFORM4FPROC, Uniform4f)                                                          \
  X(PFNGLUNIFORM4FVPROC, Uniform4fv)                                                        \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                                            \
  X(PFNGLGENTEXTURESPROC, GenTextures)                                                      \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                                                      \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                                                \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                                  \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                                        \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                                  \
  X(PFNGLGENERATEMIPMAPPROC, GenerateMipmap)                                                \
  X(PFNGLTEXBUFFERPROC, TexBuffer)                                                          \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                                              \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                                              \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                                        \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)                              \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                                \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                                            \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                                            \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                                      \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample)                \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)

struct GlApi {
#define MOTUS_GL_MEMBER(type, name) type name = nullptr;
  MOTUS_GL_FUNCTIONS(MOTUS_GL_MEMBER)
#undef MOTUS_GL_MEMBER
  std::string renderer;  // GL_RENDERER of the context it was loaded from
  std::string version;   // GL_VERSION
};

using GlProcLoader = void* (*)(const char* name);

// Loads every entry point through `loader` (the context must be current); throws RuntimeError
// naming the first missing function or a context older than 3.3.
GlApi load_gl_api(GlProcLoader loader);

// Throws RuntimeError("<what>: GL error 0x....") when the context has a pending error.
void check_gl(const GlApi& gl, const char* what);

}  // namespace motus::render
