// The few OSMesa calls, kept in their own translation unit: <GL/osmesa.h> pulls in the legacy
// <GL/gl.h>, which cannot share a file with <GL/glcorearb.h> (the renderer's GL types).
#pragma once

namespace motus::render::osmesa {

void* create_core_context();  // 3.3 core, RGBA, no depth (the renderer uses FBOs); null on failure
bool make_current(void* ctx, unsigned char* rgba, int width, int height);
void destroy(void* ctx);
void* proc_address(const char* name);

}  // namespace motus::render::osmesa
