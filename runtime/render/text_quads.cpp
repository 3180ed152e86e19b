#include "runtime/render/text_quads.h"

#include <stb/stb_easy_font.h>

namespace motus::render {

std::vector<TextVertex> text_triangles(const std::string& text, float x, float y, float scale,
                                       const glm::vec4& color, bool panel) {
  std::vector<TextVertex> out;
  if (text.empty()) return out;
  // stb_easy_font writes 4 vertices of 16 bytes per quad.
  std::vector<char> buf(text.size() * 270 + 1024);
  std::string copy = text;
  const int quads = stb_easy_font_print(0, 0, copy.data(), nullptr, buf.data(), static_cast<int>(buf.size()));
  auto quad = [&](float x0, float y0, float x1, float y1, glm::vec4 c) {
    const TextVertex a{x0, y0, c.r, c.g, c.b, c.a}, b{x1, y0, c.r, c.g, c.b, c.a}, d{x1, y1, c.r, c.g, c.b, c.a},
        e{x0, y1, c.r, c.g, c.b, c.a};
    out.insert(out.end(), {a, b, d, a, d, e});
  };
  if (panel) {
    const float w = static_cast<float>(stb_easy_font_width(copy.data())) * scale;
    const float h = static_cast<float>(stb_easy_font_height(copy.data())) * scale;
    quad(x - 6, y - 5, x + w + 6, y + h + 3, glm::vec4(0.0f, 0.0f, 0.0f, 0.45f));
  }
  for (int q = 0; q < quads; ++q) {
    const float* v = reinterpret_cast<const float*>(buf.data() + q * 64);
    // vertices: (x, y, z, rgba) x 4, in order top-left, top-right, bottom-right, bottom-left
    quad(x + v[0] * scale, y + v[1] * scale, x + v[8] * scale, y + v[9] * scale, color);
  }
  return out;
}

}  // namespace motus::render
