// Overlay text as coloured triangles in pixel space, from stb_easy_font's bitmap-free glyph
// quads (no font file needed), with an optional translucent panel behind it.
#pragma once
#include <string>
#include <vector>

#include <glm/vec4.hpp>

namespace motus::render {

struct TextVertex {
  float x, y;
  float r, g, b, a;
};

std::vector<TextVertex> text_triangles(const std::string& text, float x, float y, float scale,
                                       const glm::vec4& color, bool panel);

}  // namespace motus::render
