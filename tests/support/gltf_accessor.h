// Test helper shared by the tests that write their own glTF/VRM files with tinygltf: appends one
// accessor (4-byte aligned buffer view in buffer 0, min/max for float VEC3 as glTF requires).
#pragma once
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <glm/glm.hpp>
#include <vector>

namespace motus::test {

template <typename T>
int add_accessor(tinygltf::Model& m, const std::vector<T>& data, int component, int type, int target = 0) {
  tinygltf::Buffer& buf = m.buffers[0];
  while (buf.data.size() % 4) buf.data.push_back(0);
  const size_t offset = buf.data.size();
  buf.data.resize(offset + data.size() * sizeof(T));
  std::memcpy(buf.data.data() + offset, data.data(), data.size() * sizeof(T));
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = data.size() * sizeof(T);
  if (target) view.target = target;
  m.bufferViews.push_back(view);
  tinygltf::Accessor acc;
  acc.bufferView = static_cast<int>(m.bufferViews.size() - 1);
  acc.componentType = component;
  acc.type = type;
  acc.count = data.size() * sizeof(T) /
              (tinygltf::GetComponentSizeInBytes(component) * tinygltf::GetNumComponentsInType(type));
  if (type == TINYGLTF_TYPE_VEC3 && component == TINYGLTF_COMPONENT_TYPE_FLOAT) {
    glm::vec3 lo(1e9f), hi(-1e9f);
    for (size_t i = 0; i + 2 < data.size(); i += 3)
      for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], float(data[i + c])), hi[c] = std::max(hi[c], float(data[i + c]));
    acc.minValues = {lo.x, lo.y, lo.z};
    acc.maxValues = {hi.x, hi.y, hi.z};
  }
  m.accessors.push_back(acc);
  return static_cast<int>(m.accessors.size() - 1);
}

}  // namespace motus::test
