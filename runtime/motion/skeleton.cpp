#include "runtime/motion/skeleton.h"


#include <nlohmann/json.hpp>

#include "runtime/error.h"

// canonical.json is assembled into .rodata so the library carries its own definition; the path
// comes from the build (MOTUS_SOURCE_DIR). tests/motion checks the embedded bytes against the file.
#ifndef MOTUS_SOURCE_DIR
#error "MOTUS_SOURCE_DIR must be defined by the build"
#endif
// PE/COFF (Windows) has no section stack: the read-only data section is named, then text resumes.
#ifdef _WIN32
#define MOTUS_RODATA_BEGIN ".section .rdata,\"dr\"\n"
#define MOTUS_RODATA_END ".text\n"
#else
#define MOTUS_RODATA_BEGIN ".pushsection .rodata\n"
#define MOTUS_RODATA_END ".popsection\n"
#endif
asm(MOTUS_RODATA_BEGIN
    ".global motus_canonical_skeleton_json_begin\n"
    ".global motus_canonical_skeleton_json_end\n"
    "motus_canonical_skeleton_json_begin:\n"
    ".incbin \"" MOTUS_SOURCE_DIR "/assets/skeleton/canonical.json\"\n"
    "motus_canonical_skeleton_json_end:\n"
    ".byte 0\n"
    MOTUS_RODATA_END);
extern "C" const char motus_canonical_skeleton_json_begin[];
extern "C" const char motus_canonical_skeleton_json_end[];

namespace motus {
namespace {

constexpr std::array<std::string_view, kPartCount> kPartNames = {
    "root", "face", "head", "spine", "left_arm", "right_arm", "left_leg", "right_leg", "left_hand", "right_hand"};

glm::vec3 read_vec3(const nlohmann::json& j, const std::string& source, const std::string& what) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw InputError(source, what + " must be an array of 3 numbers");
  return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

}  // namespace

std::string_view part_name(Part p) { return kPartNames.at(static_cast<int>(p)); }

std::optional<Part> part_from_name(std::string_view name) {
  for (int i = 0; i < kPartCount; ++i)
    if (kPartNames[i] == name) return static_cast<Part>(i);
  return std::nullopt;
}

int Skeleton::find(std::string_view bone_name) const {
  for (int i = 0; i < size(); ++i)
    if (bones[i].name == bone_name) return i;
  return -1;
}

std::vector<int> Skeleton::parents() const {
  std::vector<int> p(bones.size());
  for (size_t i = 0; i < bones.size(); ++i) p[i] = bones[i].parent;
  return p;
}

std::vector<int> Skeleton::children(int bone) const {
  std::vector<int> c;
  for (int i = 0; i < size(); ++i)
    if (bones[i].parent == bone) c.push_back(i);
  return c;
}

std::vector<int> Skeleton::bones_of(Part part) const {
  std::vector<int> out;
  for (int i = 0; i < size(); ++i)
    if (bones[i].part == part) out.push_back(i);
  return out;
}

Skeleton parse_skeleton_json(std::string_view text, const std::string& source) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source, std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("bones") || !doc["bones"].is_array())
    throw InputError(source, "expected an object with a \"bones\" array");
  Skeleton s;
  s.name = doc.value("name", std::string("skeleton"));
  s.version = doc.value("version", 0);
  for (const auto& b : doc["bones"]) {
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string())
      throw InputError(source, "every bone needs a string \"name\"");
    Bone bone;
    bone.name = b["name"].get<std::string>();
    if (s.find(bone.name) >= 0) throw InputError(source, "bone " + bone.name + " is defined twice");
    if (b.contains("parent") && !b["parent"].is_null()) {
      if (!b["parent"].is_string()) throw InputError(source, "bone " + bone.name + ": parent must be a name or null");
      bone.parent = s.find(b["parent"].get<std::string>());
      if (bone.parent < 0)
        throw InputError(source, "bone " + bone.name + ": parent " + b["parent"].get<std::string>() +
                                     " must come before it");
    } else if (!s.bones.empty()) {
      throw InputError(source, "bone " + bone.name + " has no parent; only the first bone may be the root");
    }
    if (!b.contains("offset")) throw InputError(source, "bone " + bone.name + " has no offset");
    bone.offset = read_vec3(b["offset"], source, "bone " + bone.name + " offset");
    auto part = part_from_name(b.value("part", std::string()));
    if (!part) throw InputError(source, "bone " + bone.name + ": unknown part \"" + b.value("part", std::string()) + "\"");
    bone.part = *part;
    if (b.contains("tip")) bone.tip = read_vec3(b["tip"], source, "bone " + bone.name + " tip");
    s.bones.push_back(std::move(bone));
  }
  if (s.bones.empty()) throw InputError(source, "no bones");
  return s;
}

std::string_view canonical_skeleton_json() {
  return {motus_canonical_skeleton_json_begin,
          static_cast<size_t>(motus_canonical_skeleton_json_end - motus_canonical_skeleton_json_begin)};
}

const Skeleton& canonical_skeleton() {
  // Parsed once; immutable afterwards (C++ guarantees thread-safe initialisation).
  static const Skeleton s = [] {
    Skeleton k = parse_skeleton_json(canonical_skeleton_json(), "assets/skeleton/canonical.json (embedded)");
    if (k.size() != kCanonicalBones)
      throw RuntimeError("embedded canonical skeleton has " + std::to_string(k.size()) + " bones, expected " +
                         std::to_string(kCanonicalBones));
    return k;
  }();
  return s;
}

int bone_index(std::string_view name) { return canonical_skeleton().find(name); }

}  // namespace motus
