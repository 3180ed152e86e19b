// VRM 0.x / 1.0 and humanoid glTF loading through tinygltf. The humanoid map comes from the
// VRM extension when present (VRM 1.0 renames the thumb: its thumbMetacarpal / thumbProximal /
// thumbDistal are Unity's ThumbProximal / ThumbIntermediate / ThumbDistal), otherwise from node
// names equal to the Unity bone names. VRM 0.x faces -Z and is turned to face +Z.
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "runtime/error.h"
#include "runtime/render/avatar.h"

namespace motus::render {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Canonical (Unity) bone name -> the VRM 1.0 humanBones key.
std::string vrm1_key(const std::string& unity) {
  std::string k = unity;
  k[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(k[0])));
  for (const char* side : {"left", "right"}) {
    const std::string s = side;
    if (k == s + "ThumbProximal") return s + "ThumbMetacarpal";
    if (k == s + "ThumbIntermediate") return s + "ThumbProximal";
  }
  return k;
}

std::string vrm0_key(const std::string& unity) {
  std::string k = unity;
  k[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(k[0])));
  return k;
}

// Required by both VRM versions; without them the avatar cannot follow a gesture.
const char* const kRequired[] = {"Hips", "Spine", "Head", "LeftUpperArm", "LeftLowerArm", "LeftHand",
                                 "RightUpperArm", "RightLowerArm", "RightHand", "LeftUpperLeg",
                                 "LeftLowerLeg", "LeftFoot", "RightUpperLeg", "RightLowerLeg", "RightFoot"};

// A member of a JSON object, or a null value when `v` is not an object or lacks it (tinygltf's
// own Get asserts on a non-object, and extensions are whatever the file says).
const tinygltf::Value& at(const tinygltf::Value& v, const char* key) {
  static const tinygltf::Value null;
  if (!v.IsObject() || !v.Has(key)) return null;
  return v.Get(key);
}

class Reader {
 public:
  Reader(const tinygltf::Model& m, const std::string& path) : m_(m), path_(path) {}

  // Any accessor as floats (normalized integers mapped to [0,1] / [-1,1]); `comps` per element.
  std::vector<float> floats(int index, int& comps) const {
    const tinygltf::Accessor& a = accessor(index);
    comps = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    std::vector<float> out(a.count * comps);
    each(a, [&](size_t i, int c, const unsigned char* p) {
      float v = 0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: std::memcpy(&v, p, 4); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = a.normalized ? *p / 255.0f : *p; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: v = a.normalized ? std::max(*reinterpret_cast<const int8_t*>(p) / 127.0f, -1.0f) : *reinterpret_cast<const int8_t*>(p); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t u; std::memcpy(&u, p, 2); v = a.normalized ? u / 65535.0f : u; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t s; std::memcpy(&s, p, 2); v = a.normalized ? std::max(s / 32767.0f, -1.0f) : s; break; }
        default: fail("accessor " + std::to_string(index) + " has an unsupported component type");
      }
      out[i * comps + c] = v;
    });
    if (a.sparse.isSparse) apply_sparse(a, comps, out);
    return out;
  }

  std::vector<uint32_t> uints(int index, int& comps) const {
    const tinygltf::Accessor& a = accessor(index);
    comps = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    std::vector<uint32_t> out(a.count * comps);
    each(a, [&](size_t i, int c, const unsigned char* p) {
      uint32_t v = 0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = *p; break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t u; std::memcpy(&u, p, 2); v = u; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: std::memcpy(&v, p, 4); break;
        default: fail("accessor " + std::to_string(index) + " must hold unsigned integers");
      }
      out[i * comps + c] = v;
    });
    return out;
  }

  [[noreturn]] void fail(const std::string& what) const { throw InputError(path_, what); }

 private:
  const tinygltf::Accessor& accessor(int index) const {
    if (index < 0 || index >= static_cast<int>(m_.accessors.size())) fail("accessor " + std::to_string(index) + " does not exist");
    return m_.accessors[index];
  }
  // A sparse accessor (how exporters store most morph targets): the listed elements replace the
  // dense (or zero) ones.
  void apply_sparse(const tinygltf::Accessor& a, int comps, std::vector<float>& out) const {
    const auto& sp = a.sparse;
    if (sp.count <= 0) return;
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) fail("sparse accessors must hold floats");
    auto span = [&](int view_index, size_t offset, size_t bytes) -> const unsigned char* {
      if (view_index < 0 || view_index >= static_cast<int>(m_.bufferViews.size())) fail("sparse accessor names a missing buffer view");
      const tinygltf::BufferView& view = m_.bufferViews[view_index];
      if (view.buffer < 0 || view.buffer >= static_cast<int>(m_.buffers.size())) fail("buffer view names a missing buffer");
      const tinygltf::Buffer& buf = m_.buffers[view.buffer];
      if (offset + bytes > view.byteLength || view.byteOffset + offset + bytes > buf.data.size())
        fail("sparse accessor reads past the end of its buffer");
      return buf.data.data() + view.byteOffset + offset;
    };
    const size_t n = static_cast<size_t>(sp.count);
    const int isize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(sp.indices.componentType));
    if (isize != 1 && isize != 2 && isize != 4) fail("sparse indices have an unknown type");
    const unsigned char* idx = span(sp.indices.bufferView, sp.indices.byteOffset, n * isize);
    const unsigned char* val = span(sp.values.bufferView, sp.values.byteOffset, n * comps * 4);
    for (size_t i = 0; i < n; ++i) {
      uint32_t e = 0;
      if (isize == 1) e = idx[i];
      else if (isize == 2) { uint16_t u; std::memcpy(&u, idx + 2 * i, 2); e = u; }
      else std::memcpy(&e, idx + 4 * i, 4);
      if (e >= a.count) fail("sparse accessor index " + std::to_string(e) + " is past its " + std::to_string(a.count) + " elements");
      std::memcpy(&out[static_cast<size_t>(e) * comps], val + i * comps * 4, static_cast<size_t>(comps) * 4);
    }
  }

  void each(const tinygltf::Accessor& a, const std::function<void(size_t, int, const unsigned char*)>& f) const {
    if (a.bufferView < 0) return;  // all zeros (sparse-only accessors are not supported: left zero)
    const tinygltf::BufferView& view = m_.bufferViews.at(a.bufferView);
    const tinygltf::Buffer& buf = m_.buffers.at(view.buffer);
    const int comps = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
    if (comps <= 0 || csize <= 0) fail("accessor has an unknown type");
    const size_t stride = view.byteStride ? view.byteStride : static_cast<size_t>(comps * csize);
    const size_t start = view.byteOffset + a.byteOffset;
    if (a.count > 0 && (start + stride * (a.count - 1) + comps * csize > buf.data.size() ||
                        a.byteOffset + stride * (a.count - 1) + comps * csize > view.byteLength))
      fail("accessor reads past the end of its buffer");
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < comps; ++c) f(i, c, buf.data.data() + start + i * stride + c * csize);
  }

  const tinygltf::Model& m_;
  std::string path_;
};

bool has_magic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  return in.gcount() == 4 && std::memcmp(magic, "glTF", 4) == 0;
}

// A .gltf is JSON: its first non-blank byte is '{'.
bool looks_like_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char c = 0;
  while (in.get(c))
    if (!std::isspace(static_cast<unsigned char>(c))) return c == '{';
  return false;
}

// What a file that is not an avatar seems to be, for the error message.
std::string describe_content(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[12] = {};
  in.read(reinterpret_cast<char*>(b), sizeof b);
  const std::streamsize n = in.gcount();
  if (n == 0) return "the file is empty";
  auto starts = [&](const char* m, size_t k) { return n >= static_cast<std::streamsize>(k) && std::memcmp(b, m, k) == 0; };
  if (starts("\x89PNG", 4)) return "it is a PNG image";
  if (starts("\xff\xd8\xff", 3)) return "it is a JPEG image";
  if (starts("RIFF", 4)) return "it is a RIFF file (WAV audio?)";
  if (starts("PK\x03\x04", 4)) return "it is a ZIP archive: unpack it first";
  if (starts("Kaydara FBX", 11)) return "it is an FBX file: export it as VRM or glTF";
  if (starts("HIERARCHY", 9)) return "it is a BVH motion file, not an avatar";
  return "it starts with neither the GLB magic 'glTF' nor JSON";
}

double number(const tinygltf::Value& v, double fallback) { return v.IsNumber() || v.IsInt() ? v.GetNumberAsDouble() : fallback; }

// The image a glTF texture index shows, as an index into Avatar::textures (one per image); -1 if none.
int texture_image(const tinygltf::Model& model, int tex) {
  if (tex < 0 || tex >= static_cast<int>(model.textures.size())) return -1;
  const int src = model.textures[tex].source;
  return src >= 0 && src < static_cast<int>(model.images.size()) ? src : -1;
}

float srgb_to_linear(double c) {
  return static_cast<float>(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
}

// MToon's shade colour, texture and toon step: VRM 1.0's VRMC_materials_mtoon on the material,
// or VRM 0.x's materialProperties entry of the same name (its colours are sRGB, and its step,
// smoothstep(shift, shift + 1 - toony) of N.L, is rewritten as VRM 1.0's
// linearstep(-1 + toony, 1 - toony) of N.L + shift).
void read_mtoon(const tinygltf::Model& model, int index, AvatarMaterial& am) {
  const tinygltf::Material& mat = model.materials[index];
  if (auto it = mat.extensions.find("VRMC_materials_mtoon"); it != mat.extensions.end() && it->second.IsObject()) {
    const tinygltf::Value& x = it->second;
    am.toon = true;
    const tinygltf::Value& c = at(x, "shadeColorFactor");
    if (c.IsArray() && c.ArrayLen() >= 3)
      am.shade_color = {number(c.Get(0), 0), number(c.Get(1), 0), number(c.Get(2), 0)};
    am.shade_texture = texture_image(model, static_cast<int>(number(at(at(x, "shadeMultiplyTexture"), "index"), -1)));
    am.shade_shift = static_cast<float>(number(at(x, "shadingShiftFactor"), 0.0));
    am.shade_toony = static_cast<float>(std::clamp(number(at(x, "shadingToonyFactor"), 0.9), 0.0, 1.0));
    return;
  }
  auto vrm = model.extensions.find("VRM");
  if (vrm == model.extensions.end()) return;
  const tinygltf::Value& props = at(vrm->second, "materialProperties");
  if (!props.IsArray()) return;
  const tinygltf::Value* entry = nullptr;
  for (size_t i = 0; i < props.ArrayLen(); ++i) {
    const tinygltf::Value& e = props.Get(static_cast<int>(i));
    if (at(e, "name").IsString() && at(e, "name").Get<std::string>() == mat.name) {
      entry = &e;
      break;
    }
  }
  if (!entry && index < static_cast<int>(props.ArrayLen())) entry = &props.Get(index);
  if (!entry || !at(*entry, "shader").IsString() || at(*entry, "shader").Get<std::string>() != "VRM/MToon") return;
  am.toon = true;
  const tinygltf::Value& c = at(at(*entry, "vectorProperties"), "_ShadeColor");
  if (c.IsArray() && c.ArrayLen() >= 3)
    am.shade_color = {srgb_to_linear(number(c.Get(0), 0)), srgb_to_linear(number(c.Get(1), 0)), srgb_to_linear(number(c.Get(2), 0))};
  const tinygltf::Value& tex = at(at(*entry, "textureProperties"), "_ShadeTexture");
  am.shade_texture = texture_image(model, static_cast<int>(number(tex, -1)));
  const tinygltf::Value& f = at(*entry, "floatProperties");
  const double toony = std::clamp(number(at(f, "_ShadeToony"), 0.9), 0.0, 1.0), shift = number(at(f, "_ShadeShift"), 0.0);
  am.shade_toony = static_cast<float>((1.0 + toony) / 2.0);
  am.shade_shift = static_cast<float>((toony - 1.0) / 2.0 - shift);
}

struct TargetName {
  int mesh, morph;
  std::string name;
};

// The preset a VRM 0.x presetName / VRM 1.0 expression key / plain morph target name stands for;
// -1 = none. Per-eye blinks come back as kBlinkLeft / kBlinkRight.
constexpr int kBlinkLeft = 100, kBlinkRight = 101, kLook = 200;  // kLook + LookDir
int preset_for(const std::string& name) {
  const std::string k = lower(name);
  for (int d = 0; d < kLookDirs; ++d)
    if (k == lower(kLookNames[static_cast<size_t>(d)])) return kLook + d;
  for (int p = 0; p < kFacePresets; ++p)
    if (k == lower(kFacePresetNames[p]) || k == lower(kFacePresetNamesVrm1[p])) return p;
  if (k == "blink_l" || k == "blinkleft" || k == "eyeblinkleft") return kBlinkLeft;
  if (k == "blink_r" || k == "blinkright" || k == "eyeblinkright") return kBlinkRight;
  if (k == "jawopen") return static_cast<int>(FacePreset::A);
  return -1;
}

AvatarExpression::Override parse_override(const tinygltf::Value& v) {
  if (!v.IsString()) return AvatarExpression::Override::None;
  const std::string s = v.Get<std::string>();
  return s == "block" ? AvatarExpression::Override::Block
         : s == "blend" ? AvatarExpression::Override::Blend
                        : AvatarExpression::Override::None;
}


// The face presets from the VRM extension (VRM 0.x blend shape groups bind glTF meshes with
// weights 0..100; VRM 1.0 expressions bind nodes with weights 0..1), or for a plain glTF from
// morph targets named as the presets. Binds to targets that do not exist are dropped.
void read_expressions(const tinygltf::Model& model, const std::vector<int>& mesh_of_node,
                      const std::map<int, std::vector<int>>& meshes_of_gltf_mesh,
                      const std::vector<TargetName>& target_names, Avatar& av) {
  AvatarExpression left, right;
  auto slot = [&](int preset) -> AvatarExpression* {
    if (preset == kBlinkLeft) return &left;
    if (preset == kBlinkRight) return &right;
    if (preset >= kLook && preset < kLook + kLookDirs) return &av.look[static_cast<size_t>(preset - kLook)];
    return preset >= 0 && preset < kFacePresets ? &av.expressions[preset] : nullptr;
  };
  auto bind = [&](AvatarExpression& e, int mesh, int morph, float weight) {
    if (mesh < 0 || mesh >= static_cast<int>(av.meshes.size()) || morph < 0 ||
        morph >= static_cast<int>(av.meshes[mesh].morphs.size()) || weight <= 0)
      return;
    e.binds.push_back({mesh, morph, std::min(weight, 1.0f)});
  };
  if (auto it = model.extensions.find("VRMC_vrm"); it != model.extensions.end()) {
    const tinygltf::Value& preset = at(at(it->second, "expressions"), "preset");
    if (preset.IsObject())
      for (const std::string& key : preset.Keys()) {
        AvatarExpression* e = slot(preset_for(key));
        const tinygltf::Value& x = preset.Get(key);
        if (!e || !x.IsObject()) continue;
        e->binary = at(x, "isBinary").IsBool() && at(x, "isBinary").Get<bool>();
        e->blink = parse_override(at(x, "overrideBlink"));
        e->mouth = parse_override(at(x, "overrideMouth"));
        const tinygltf::Value& binds = at(x, "morphTargetBinds");
        for (size_t b = 0; binds.IsArray() && b < binds.ArrayLen(); ++b) {
          const tinygltf::Value& m = binds.Get(static_cast<int>(b));
          const int node = static_cast<int>(number(at(m, "node"), -1));
          if (node < 0 || node >= static_cast<int>(mesh_of_node.size())) continue;
          bind(*e, mesh_of_node[node], static_cast<int>(number(at(m, "index"), -1)), static_cast<float>(number(at(m, "weight"), 1.0)));
        }
      }
  } else if (auto it0 = model.extensions.find("VRM"); it0 != model.extensions.end()) {
    const tinygltf::Value& groups = at(at(it0->second, "blendShapeMaster"), "blendShapeGroups");
    for (size_t g = 0; groups.IsArray() && g < groups.ArrayLen(); ++g) {
      const tinygltf::Value& x = groups.Get(static_cast<int>(g));
      int p = at(x, "presetName").IsString() ? preset_for(at(x, "presetName").Get<std::string>()) : -1;
      if (p < 0 && at(x, "name").IsString()) p = preset_for(at(x, "name").Get<std::string>());
      AvatarExpression* e = slot(p);
      if (!e || !e->binds.empty()) continue;  // the first group of a preset wins
      e->binary = at(x, "isBinary").IsBool() && at(x, "isBinary").Get<bool>();
      const tinygltf::Value& binds = at(x, "binds");
      for (size_t b = 0; binds.IsArray() && b < binds.ArrayLen(); ++b) {
        const tinygltf::Value& m = binds.Get(static_cast<int>(b));
        const auto found = meshes_of_gltf_mesh.find(static_cast<int>(number(at(m, "mesh"), -1)));
        if (found == meshes_of_gltf_mesh.end()) continue;
        for (int mesh : found->second)
          bind(*e, mesh, static_cast<int>(number(at(m, "index"), -1)), static_cast<float>(number(at(m, "weight"), 100.0) / 100.0));
      }
    }
  } else {
    for (const TargetName& t : target_names)
      if (AvatarExpression* e = slot(preset_for(t.name))) bind(*e, t.mesh, t.morph, 1.0f);
  }
  // An avatar that only blinks each eye on its own blinks both for Blink.
  AvatarExpression& blink = av.expressions[static_cast<int>(FacePreset::Blink)];
  if (blink.binds.empty()) {
    for (const AvatarExpression* e : {&left, &right}) blink.binds.insert(blink.binds.end(), e->binds.begin(), e->binds.end());
    blink.binary = left.binary || right.binary;
  }
}

// The LookAt: its type, range maps and eye bones (VRM 0.x firstPerson + humanoid leftEye /
// rightEye, VRM 1.0 lookAt + humanoid). `node_of` maps a glTF node to the avatar's.
void read_look_at(const tinygltf::Model& model, const std::function<int(int)>& node_of, Avatar& av) {
  auto range = [](const tinygltf::Value& v, const char* in, const char* out, LookRange fallback) {
    if (!v.IsObject()) return fallback;
    LookRange r;
    r.input_max = static_cast<float>(number(at(v, in), fallback.input_max));
    r.output_scale = static_cast<float>(number(at(v, out), fallback.output_scale));
    return r.input_max > 0 ? r : fallback;
  };
  std::string type;
  const tinygltf::Value* src = nullptr;
  const char *in = nullptr, *out = nullptr, *keys[4] = {};
  if (auto it = model.extensions.find("VRMC_vrm"); it != model.extensions.end()) {
    src = &at(it->second, "lookAt");
    if (at(*src, "type").IsString()) type = lower(at(*src, "type").Get<std::string>());
    in = "inputMaxValue", out = "outputScale";
    keys[0] = "rangeMapHorizontalOuter", keys[1] = "rangeMapHorizontalInner", keys[2] = "rangeMapVerticalDown",
    keys[3] = "rangeMapVerticalUp";
    const tinygltf::Value& bones = at(at(it->second, "humanoid"), "humanBones");
    for (int e = 0; e < 2; ++e) {
      const tinygltf::Value& b = at(bones, e == 0 ? "leftEye" : "rightEye");
      if (at(b, "node").IsInt()) av.eye_nodes[static_cast<size_t>(e)] = node_of(at(b, "node").GetNumberAsInt());
    }
  } else if (auto it0 = model.extensions.find("VRM"); it0 != model.extensions.end()) {
    src = &at(it0->second, "firstPerson");
    if (at(*src, "lookAtTypeName").IsString()) type = lower(at(*src, "lookAtTypeName").Get<std::string>());
    in = "xRange", out = "yRange";
    keys[0] = "lookAtHorizontalOuter", keys[1] = "lookAtHorizontalInner", keys[2] = "lookAtVerticalDown",
    keys[3] = "lookAtVerticalUp";
    const tinygltf::Value& bones = at(at(it0->second, "humanoid"), "humanBones");
    for (size_t i = 0; bones.IsArray() && i < bones.ArrayLen(); ++i) {
      const tinygltf::Value& e = bones.Get(static_cast<int>(i));
      if (!at(e, "bone").IsString() || !at(e, "node").IsInt()) continue;
      const std::string name = at(e, "bone").Get<std::string>();
      if (name == "leftEye" || name == "rightEye") av.eye_nodes[name == "leftEye" ? 0 : 1] = node_of(at(e, "node").GetNumberAsInt());
    }
  }
  const bool bones = type == "bone" && (av.eye_nodes[0] >= 0 || av.eye_nodes[1] >= 0);
  bool has_look = false;
  for (const AvatarExpression& e : av.look) has_look |= !e.binds.empty();
  const bool expressions = (type == "blendshape" || type == "expression") && has_look;
  av.look_at = bones ? Avatar::LookAt::Bone : expressions ? Avatar::LookAt::Expression : Avatar::LookAt::None;
  const LookRanges d = bones ? LookRanges::bones() : LookRanges::expressions();
  if (src && in) {
    av.look_ranges.horizontal_outer = range(at(*src, keys[0]), in, out, d.horizontal_outer);
    av.look_ranges.horizontal_inner = range(at(*src, keys[1]), in, out, d.horizontal_inner);
    av.look_ranges.vertical_down = range(at(*src, keys[2]), in, out, d.vertical_down);
    av.look_ranges.vertical_up = range(at(*src, keys[3]), in, out, d.vertical_up);
  } else {
    av.look_ranges = d;
  }
}

}  // namespace

Avatar load_avatar(const std::string& path) {
  {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw InputError(path, "is a folder, not an avatar file");
  }
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path, "cannot open the avatar file");
  }
  const bool binary = has_magic(path);
  if (!binary && !looks_like_json(path))
    throw InputError(path, "not a VRM / glTF / GLB avatar (" + describe_content(path) + ")");
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                         : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  if (!ok) {
    std::string e = err.empty() ? "not a glTF / GLB / VRM file" : err;
    e.erase(std::remove(e.begin(), e.end(), '\n'), e.end());
    throw InputError(path, "cannot read as glTF: " + e);
  }
  Reader rd(model, path);
  Avatar av;
  av.name = path.substr(path.find_last_of('/') + 1);

  // Node order: parents before children, walking the scene roots.
  const size_t n = model.nodes.size();
  std::vector<int> parent(n, -1);
  for (size_t i = 0; i < n; ++i)
    for (int c : model.nodes[i].children) {
      if (c < 0 || c >= static_cast<int>(n) || parent[c] >= 0) rd.fail("node tree is malformed");
      parent[c] = static_cast<int>(i);
    }
  std::vector<int> remap(n, -1);
  std::function<void(int, int)> visit = [&](int node, int depth) {
    if (depth > 512) rd.fail("node tree is too deep or cyclic");
    remap[node] = static_cast<int>(av.nodes.size());
    const tinygltf::Node& src = model.nodes[node];
    AvatarNode dst;
    dst.name = src.name;
    dst.parent = parent[node] >= 0 ? remap[parent[node]] : -1;
    if (src.matrix.size() == 16) {
      glm::dmat4 m = glm::make_mat4(src.matrix.data());
      dst.translation = glm::vec3(m[3]);
      glm::vec3 sx(m[0]), sy(m[1]), sz(m[2]);
      dst.scale = {glm::length(sx), glm::length(sy), glm::length(sz)};
      dst.rotation = glm::quat_cast(glm::mat3(sx / dst.scale.x, sy / dst.scale.y, sz / dst.scale.z));
    } else {
      if (src.translation.size() == 3) dst.translation = {src.translation[0], src.translation[1], src.translation[2]};
      if (src.rotation.size() == 4)
        dst.rotation = glm::quat(static_cast<float>(src.rotation[3]), static_cast<float>(src.rotation[0]),
                                 static_cast<float>(src.rotation[1]), static_cast<float>(src.rotation[2]));
      if (src.scale.size() == 3) dst.scale = {src.scale[0], src.scale[1], src.scale[2]};
    }
    av.nodes.push_back(dst);
    for (int c : src.children) visit(c, depth + 1);
  };
  for (size_t i = 0; i < n; ++i)
    if (parent[i] < 0) visit(static_cast<int>(i), 0);

  // Humanoid map and orientation.
  const Skeleton& skel = canonical_skeleton();
  auto set_bone = [&](int bone, int node) {
    if (node < 0 || node >= static_cast<int>(n)) rd.fail("humanoid bone " + skel.bones[bone].name + " names a missing node");
    av.humanoid[bone] = remap[node];
  };
  if (auto it = model.extensions.find("VRMC_vrm"); it != model.extensions.end()) {
    av.kind = "vrm1";
    const tinygltf::Value& bones = at(at(it->second, "humanoid"), "humanBones");
    if (!bones.IsObject()) rd.fail("VRMC_vrm has no humanoid.humanBones");
    for (int b = 0; b < skel.size(); ++b) {
      const tinygltf::Value& entry = bones.Get(vrm1_key(skel.bones[b].name));
      if (entry.IsObject() && at(entry, "node").IsInt()) set_bone(b, at(entry, "node").GetNumberAsInt());
    }
  } else if (auto it0 = model.extensions.find("VRM"); it0 != model.extensions.end()) {
    av.kind = "vrm0";
    av.orientation = glm::angleAxis(glm::pi<float>(), glm::vec3(0, 1, 0));
    const tinygltf::Value& bones = at(at(it0->second, "humanoid"), "humanBones");
    if (!bones.IsArray()) rd.fail("VRM extension has no humanoid.humanBones");
    std::map<std::string, int> by_name;
    for (size_t i = 0; i < bones.ArrayLen(); ++i) {
      const tinygltf::Value& e = bones.Get(static_cast<int>(i));
      if (at(e, "bone").IsString() && at(e, "node").IsInt()) by_name[at(e, "bone").Get<std::string>()] = at(e, "node").GetNumberAsInt();
    }
    for (int b = 0; b < skel.size(); ++b)
      if (auto f = by_name.find(vrm0_key(skel.bones[b].name)); f != by_name.end()) set_bone(b, f->second);
  } else {
    av.kind = "gltf";
    std::map<std::string, int> by_name;
    for (size_t i = 0; i < n; ++i) by_name[lower(model.nodes[i].name)] = static_cast<int>(i);
    for (int b = 0; b < skel.size(); ++b)
      if (auto f = by_name.find(lower(skel.bones[b].name)); f != by_name.end()) set_bone(b, f->second);
  }
  std::string missing;
  for (const char* req : kRequired)
    if (av.humanoid[bone_index(req)] < 0) missing += (missing.empty() ? "" : ", ") + std::string(req);
  if (!missing.empty())
    rd.fail(std::string("not a humanoid avatar (") +
            (av.kind == "gltf" ? "no VRM humanoid extension and no nodes named as the humanoid bones; "
                               : "its humanoid map ") +
            "missing: " + missing + ")");

  // Skins.
  for (const tinygltf::Skin& s : model.skins) {
    AvatarSkin skin;
    for (int j : s.joints) {
      if (j < 0 || j >= static_cast<int>(n)) rd.fail("skin joint " + std::to_string(j) + " does not exist");
      skin.joints.push_back(remap[j]);
    }
    skin.inverse_bind.assign(skin.joints.size(), glm::mat4(1.0f));
    if (s.inverseBindMatrices >= 0) {
      int comps = 0;
      std::vector<float> m = rd.floats(s.inverseBindMatrices, comps);
      if (comps != 16 || m.size() / 16 < skin.joints.size()) rd.fail("skin inverse bind matrices do not match its joints");
      for (size_t j = 0; j < skin.joints.size(); ++j) skin.inverse_bind[j] = glm::make_mat4(&m[j * 16]);
    }
    av.skins.push_back(std::move(skin));
  }

  // Textures and materials.
  for (const tinygltf::Image& img : model.images) {
    AvatarTexture t;
    if (img.width > 0 && img.height > 0 && img.component > 0 && img.bits == 8 && !img.image.empty()) {
      t.width = img.width;
      t.height = img.height;
      t.rgba.resize(static_cast<size_t>(img.width) * img.height * 4, 255);
      for (size_t p = 0; p < static_cast<size_t>(img.width) * img.height; ++p)
        for (int c = 0; c < std::min(img.component, 4); ++c) t.rgba[p * 4 + c] = img.image[p * img.component + c];
      if (img.component < 3)
        for (size_t p = 0; p < static_cast<size_t>(img.width) * img.height; ++p) t.rgba[p * 4 + 1] = t.rgba[p * 4 + 2] = t.rgba[p * 4];
    } else {
      t.width = t.height = 1;
      t.rgba = {255, 255, 255, 255};
    }
    av.textures.push_back(std::move(t));
  }
  for (const tinygltf::Material& mat : model.materials) {
    AvatarMaterial am;
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4) am.base_color = {f[0], f[1], f[2], f[3]};
    const int tex = mat.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0 && tex < static_cast<int>(model.textures.size())) {
      const int src = model.textures[tex].source;
      if (src >= 0 && src < static_cast<int>(av.textures.size())) am.texture = src;
    }
    am.alpha = mat.alphaMode == "BLEND" ? AvatarMaterial::Alpha::Blend
               : mat.alphaMode == "MASK" ? AvatarMaterial::Alpha::Mask
                                         : AvatarMaterial::Alpha::Opaque;
    am.alpha_cutoff = static_cast<float>(mat.alphaCutoff);
    am.double_sided = mat.doubleSided;
    read_mtoon(model, static_cast<int>(av.materials.size()), am);
    av.materials.push_back(am);
  }
  const int default_material = static_cast<int>(av.materials.size());
  av.materials.push_back(AvatarMaterial{});

  // Meshes: every node with a mesh; all triangle primitives merged per node.
  std::vector<int> mesh_of_node(n, -1);
  std::map<int, std::vector<int>> meshes_of_gltf_mesh;
  std::vector<TargetName> target_names;
  for (size_t i = 0; i < n; ++i) {
    const tinygltf::Node& node = model.nodes[i];
    if (node.mesh < 0) continue;
    if (node.mesh >= static_cast<int>(model.meshes.size())) rd.fail("node " + std::to_string(i) + " names a missing mesh");
    AvatarMesh mesh;
    mesh.node = remap[i];
    if (node.skin >= 0) {
      if (node.skin >= static_cast<int>(av.skins.size())) rd.fail("node " + std::to_string(i) + " names a missing skin");
      mesh.skin = node.skin;
    }
    for (const tinygltf::Primitive& prim : model.meshes[node.mesh].primitives) {
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
      auto attr = [&](const char* name) {
        auto it = prim.attributes.find(name);
        return it == prim.attributes.end() ? -1 : it->second;
      };
      if (attr("POSITION") < 0) continue;
      int c = 0;
      std::vector<float> pos = rd.floats(attr("POSITION"), c);
      if (c != 3) rd.fail("POSITION must be VEC3");
      const size_t count = pos.size() / 3, base = mesh.vertices.size();
      mesh.vertices.resize(base + count);
      for (size_t v = 0; v < count; ++v) mesh.vertices[base + v].position = glm::make_vec3(&pos[v * 3]);
      bool have_normals = false;
      if (attr("NORMAL") >= 0) {
        std::vector<float> nrm = rd.floats(attr("NORMAL"), c);
        if (c == 3 && nrm.size() == pos.size()) {
          have_normals = true;
          for (size_t v = 0; v < count; ++v) mesh.vertices[base + v].normal = glm::make_vec3(&nrm[v * 3]);
        }
      }
      if (attr("TEXCOORD_0") >= 0) {
        std::vector<float> uv = rd.floats(attr("TEXCOORD_0"), c);
        if (c == 2 && uv.size() / 2 == count)
          for (size_t v = 0; v < count; ++v) mesh.vertices[base + v].uv = glm::make_vec2(&uv[v * 2]);
      }
      if (attr("COLOR_0") >= 0) {
        std::vector<float> col = rd.floats(attr("COLOR_0"), c);
        if ((c == 3 || c == 4) && col.size() / c == count)
          for (size_t v = 0; v < count; ++v)
            mesh.vertices[base + v].color = glm::vec4(col[v * c], col[v * c + 1], col[v * c + 2], c == 4 ? col[v * c + 3] : 1.0f);
      }
      if (mesh.skin >= 0 && attr("JOINTS_0") >= 0 && attr("WEIGHTS_0") >= 0) {
        std::vector<uint32_t> jt = rd.uints(attr("JOINTS_0"), c);
        int cw = 0;
        std::vector<float> wt = rd.floats(attr("WEIGHTS_0"), cw);
        if (c != 4 || cw != 4 || jt.size() / 4 != count || wt.size() / 4 != count) rd.fail("JOINTS_0 / WEIGHTS_0 must be VEC4 per vertex");
        const size_t joints = av.skins[mesh.skin].joints.size();
        for (size_t v = 0; v < count; ++v) {
          AvatarVertex& vx = mesh.vertices[base + v];
          float sum = 0;
          for (int k = 0; k < 4; ++k) {
            if (jt[v * 4 + k] >= joints) rd.fail("a vertex names skin joint " + std::to_string(jt[v * 4 + k]) + " that does not exist");
            vx.joints[k] = static_cast<uint16_t>(jt[v * 4 + k]);
            vx.weights[k] = wt[v * 4 + k];
            sum += wt[v * 4 + k];
          }
          for (int k = 0; k < 4; ++k) vx.weights[k] = sum > 0 ? vx.weights[k] / sum : (k == 0 ? 1.0f : 0.0f);
        }
      } else if (mesh.skin >= 0) {
        mesh.skin = -1;  // a skinned node without weights draws rigidly with its node
      }
      const uint32_t first = static_cast<uint32_t>(mesh.indices.size());
      if (prim.indices >= 0) {
        std::vector<uint32_t> idx = rd.uints(prim.indices, c);
        for (uint32_t x : idx) {
          if (x >= count) rd.fail("an index points past the vertices of its primitive");
          mesh.indices.push_back(static_cast<uint32_t>(base) + x);
        }
      } else {
        for (size_t v = 0; v < count; ++v) mesh.indices.push_back(static_cast<uint32_t>(base + v));
      }
      mesh.indices.resize(first + (mesh.indices.size() - first) / 3 * 3);
      if (!have_normals) {
        for (uint32_t t = first; t + 2 < mesh.indices.size(); t += 3) {
          auto& a = mesh.vertices[mesh.indices[t]];
          auto& b = mesh.vertices[mesh.indices[t + 1]];
          auto& d = mesh.vertices[mesh.indices[t + 2]];
          glm::vec3 fn = glm::cross(b.position - a.position, d.position - a.position);
          for (AvatarVertex* x : {&a, &b, &d}) x->normal = (x->normal == glm::vec3(0, 1, 0) ? glm::vec3(0) : x->normal) + fn;
        }
        for (size_t v = base; v < mesh.vertices.size(); ++v) {
          float l = glm::length(mesh.vertices[v].normal);
          mesh.vertices[v].normal = l > 0 ? mesh.vertices[v].normal / l : glm::vec3(0, 1, 0);
        }
      }
      // Morph targets (glTF requires the same count on every primitive of a mesh), kept sparse.
      for (size_t k = 0; k < prim.targets.size(); ++k) {
        if (mesh.morphs.size() <= k) mesh.morphs.resize(k + 1);
        AvatarMorph& t = mesh.morphs[k];
        std::vector<float> dp, dn;
        if (auto it = prim.targets[k].find("POSITION"); it != prim.targets[k].end()) {
          dp = rd.floats(it->second, c);
          if (c != 3 || dp.size() != pos.size()) rd.fail("morph target " + std::to_string(k) + " POSITION must be VEC3 per vertex");
        }
        if (auto it = prim.targets[k].find("NORMAL"); it != prim.targets[k].end()) {
          dn = rd.floats(it->second, c);
          if (c != 3 || dn.size() != pos.size()) dn.clear();
        }
        for (size_t v = 0; v < count; ++v) {
          const glm::vec3 d = dp.empty() ? glm::vec3(0) : glm::make_vec3(&dp[v * 3]);
          const glm::vec3 dnv = dn.empty() ? glm::vec3(0) : glm::make_vec3(&dn[v * 3]);
          if (d == glm::vec3(0) && dnv == glm::vec3(0)) continue;
          t.vertices.push_back(static_cast<uint32_t>(base + v));
          t.position.push_back(d);
          t.normal.push_back(dnv);
        }
      }
      const int mat = prim.material >= 0 && prim.material < default_material ? prim.material : default_material;
      mesh.primitives.push_back({first, static_cast<uint32_t>(mesh.indices.size()) - first, mat});
    }
    if (!mesh.indices.empty()) {
      mesh_of_node[i] = static_cast<int>(av.meshes.size());
      meshes_of_gltf_mesh[node.mesh].push_back(static_cast<int>(av.meshes.size()));
      if (const auto& names = at(model.meshes[node.mesh].extras, "targetNames"); names.IsArray())
        for (size_t k = 0; k < names.ArrayLen() && k < mesh.morphs.size(); ++k)
          if (names.Get(static_cast<int>(k)).IsString())
            target_names.push_back({static_cast<int>(av.meshes.size()), static_cast<int>(k), names.Get(static_cast<int>(k)).Get<std::string>()});
      av.meshes.push_back(std::move(mesh));
    }
  }
  // Rigid avatars (a mesh per bone, as in many VRM 1.0 robots and props) pose through their nodes;
  // only a file with nothing to draw is refused.
  if (av.meshes.empty()) rd.fail("has no triangle mesh to draw");
  read_expressions(model, mesh_of_node, meshes_of_gltf_mesh, target_names, av);
  read_look_at(model, [&](int node) { return node >= 0 && node < static_cast<int>(n) ? remap[node] : -1; }, av);
  return av;
}

Avatar avatar_or_default(const std::string& path) { return path.empty() ? make_default_avatar() : load_avatar(path); }

}  // namespace motus::render
