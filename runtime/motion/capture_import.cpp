#include "runtime/motion/capture_import.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>

#include <glm/gtx/quaternion.hpp>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/npy.h"

namespace motus {
namespace {

// SMPL-X joint order (55): body 0..21, jaw 22, eyes 23-24, then 15 per hand (index, middle,
// pinky, ring, thumb x 1..3), left hand from 25, right from 40.
std::array<int, 55> smplx_to_canonical() {
  std::array<int, 55> m;
  m.fill(-1);
  const char* body[22] = {"Hips",         "LeftUpperLeg", "RightUpperLeg", "Spine",        "LeftLowerLeg",
                          "RightLowerLeg", "Chest",       "LeftFoot",      "RightFoot",    "UpperChest",
                          "LeftToes",     "RightToes",    "Neck",          "LeftShoulder", "RightShoulder",
                          "Head",         "LeftUpperArm", "RightUpperArm", "LeftLowerArm", "RightLowerArm",
                          "LeftHand",     "RightHand"};
  for (int j = 0; j < 22; ++j) m[j] = bone_index(body[j]);
  const char* fingers[5] = {"Index", "Middle", "Little", "Ring", "Thumb"};
  const char* segs[3] = {"Proximal", "Intermediate", "Distal"};
  for (auto [side, base] : {std::pair{"Left", 25}, std::pair{"Right", 40}})
    for (int f = 0; f < 5; ++f)
      for (int g = 0; g < 3; ++g) m[base + 3 * f + g] = bone_index(std::string(side) + fingers[f] + segs[g]);
  return m;
}

// The SMPL-X body model (not shipped) puts the neutral pelvis about 0.35 m below `trans`.
constexpr double kPelvisY = -0.35;

glm::dquat rotvec(double x, double y, double z) {
  const glm::dvec3 v(x, y, z);
  const double a = glm::length(v);
  if (a < 1e-12) return glm::dquat(1, 0, 0, 0);
  return glm::angleAxis(a, v / a);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void require_finite(const NpyArray& a, const std::string& path, const char* what) {
  for (double v : a.data)
    if (!std::isfinite(v)) throw InputError(path, std::string("non-finite values in '") + what + "'");
}

}  // namespace

MotionClip read_smplx_npz(const std::string& path) {
  NpzFile z(path);
  for (const char* key : {"poses", "trans"})
    if (!z.has(key)) throw InputError(path, std::string("not an SMPL-X motion file (no '") + key + "')");
  NpyArray poses = z.array("poses"), trans = z.array("trans");
  auto shape_str = [](const NpyArray& a) {
    std::string s = "(";
    for (size_t i = 0; i < a.shape.size(); ++i) s += (i ? ", " : "") + std::to_string(a.shape[i]);
    return s + (a.shape.size() == 1 ? ",)" : ")");
  };
  if (poses.shape.size() != 2 || poses.dim(1) != 165 || trans.shape.size() != 2 || trans.dim(0) != poses.dim(0) ||
      trans.dim(1) != 3)
    throw InputError(path, "expected poses (T,165) and trans (T,3), got " + shape_str(poses) + " and " + shape_str(trans));
  require_finite(poses, path, "poses");
  require_finite(trans, path, "trans");
  const int T = static_cast<int>(poses.dim(0));
  if (T == 0) throw InputError(path, "zero frames");
  double fps = 30.0;
  if (z.has("mocap_frame_rate")) {
    NpyArray r = z.array("mocap_frame_rate");
    if (r.size() != 1 || !(r.data[0] > 0 && r.data[0] <= 1000)) throw InputError(path, "implausible mocap_frame_rate");
    fps = r.data[0];
  }
  const auto map = smplx_to_canonical();
  MotionClip c;
  c.fps = fps;
  c.resize(T);
  std::vector<glm::dquat> hips(T);
  glm::dvec3 up_sum(0.0);
  for (int t = 0; t < T; ++t) {
    const double* p = poses.data.data() + static_cast<size_t>(t) * 165;
    for (int j = 0; j < 55; ++j)
      if (map[j] >= 0) c.rot(t, map[j]) = glm::quat(rotvec(p[3 * j], p[3 * j + 1], p[3 * j + 2]));
    hips[t] = rotvec(p[0], p[1], p[2]);
    up_sum += hips[t] * glm::dvec3(0, 1, 0);
  }
  // The capture's up axis: where the hips' +Y points on average (AMASS-style files are Z-up).
  const glm::dvec3 up = up_sum / static_cast<double>(T);
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(up[a]) > std::abs(up[axis])) axis = a;
  glm::dquat fix(1, 0, 0, 0);
  const double h = glm::pi<double>() / 2;
  if (axis == 1 && up[1] <= 0) fix = rotvec(glm::pi<double>(), 0, 0);
  if (axis == 2) fix = rotvec(up[2] > 0 ? -h : h, 0, 0);
  if (axis == 0) fix = rotvec(0, 0, up[0] > 0 ? h : -h);
  const bool turned = !(axis == 1 && up[1] > 0);
  std::vector<double> heights(T);
  for (int t = 0; t < T; ++t) {
    c.rot(t, 0) = glm::quat(glm::normalize(fix * hips[t]));
    const glm::dvec3 tr(trans.data[3 * t], trans.data[3 * t + 1], trans.data[3 * t + 2]);
    const glm::dvec3 r = turned ? fix * tr : tr + glm::dvec3(0, kPelvisY, 0);
    heights[t] = r.y;
    c.root_positions[t] = glm::vec3(r);
  }
  if (turned) {  // Z-up captures put the floor at z = 0: stand the pelvis at a typical height
    const double dy = 0.95 - median(heights);
    for (auto& r : c.root_positions) r.y = static_cast<float>(r.y + dy);
  }
  c.parts = kAllParts;
  c.parts[static_cast<int>(Part::Face)] = false;
  c.meta.source = "smplx";
  c.meta.file = path;
  return c;
}

MotionClip read_zeggs9_npy(const std::string& path) {
  NpyArray a = load_npy(path);
  if (a.shape.size() != 3 || a.dim(1) != 9 || a.dim(2) != 7) {
    std::string s;
    for (auto d : a.shape) s += (s.empty() ? "" : ", ") + std::to_string(d);
    throw InputError(path, "expected a ZEGGS 9-joint array (T,9,7), got (" + s + ")");
  }
  const int T = static_cast<int>(a.dim(0));
  if (T == 0) throw InputError(path, "zero frames");
  require_finite(a, path, "array");
  static const int parents[9] = {-1, 0, 1, 2, 3, 4, 2, 6, 7};
  static const char* names[9] = {"Hips",          "Spine",        "Chest",        "RightUpperArm", "RightLowerArm",
                                 "RightHand",     "LeftUpperArm", "LeftLowerArm", "LeftHand"};
  SourceSkeleton s;
  for (int j = 0; j < 9; ++j) s.names.push_back(names[j]), s.parents.push_back(parents[j]);
  s.end_sites.resize(9);
  s.offsets.assign(9, glm::dvec3(0.0));
  auto at = [&](int t, int j, int k) { return a.data[(static_cast<size_t>(t) * 9 + j) * 7 + k]; };
  std::vector<glm::dquat> G(static_cast<size_t>(T) * 9);
  std::vector<glm::dvec3> P(static_cast<size_t>(T) * 9);
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < 9; ++j) {
      glm::dquat q(at(t, j, 6), at(t, j, 3), at(t, j, 4), at(t, j, 5));
      if (glm::length(q) < 1e-9) throw InputError(path, "zero quaternion at frame " + std::to_string(t));
      G[t * 9 + j] = glm::normalize(q);
      P[t * 9 + j] = {at(t, j, 0), at(t, j, 1), at(t, j, 2)};
    }
  SourceMotion m;
  m.fps = 60.0;
  m.frames = T;
  m.local.resize(G.size());
  m.translation.resize(G.size());
  for (int j = 0; j < 9; ++j) {
    const int p = parents[j];
    glm::dvec3 sum(0.0);
    for (int t = 0; t < T; ++t) {
      if (p < 0) {
        m.local[t * 9 + j] = G[t * 9 + j];
        continue;
      }
      const glm::dquat gp_inv = glm::inverse(G[t * 9 + p]);
      m.local[t * 9 + j] = glm::normalize(gp_inv * G[t * 9 + j]);
      sum += gp_inv * (P[t * 9 + j] - P[t * 9 + p]);
    }
    if (p >= 0) s.offsets[j] = sum / static_cast<double>(T);
    for (int t = 0; t < T; ++t) m.translation[t * 9 + j] = p < 0 ? P[t * 9 + j] : s.offsets[j];
  }
  BoneMap map;
  map.fill(-1);
  for (int j = 0; j < 9; ++j) map[bone_index(names[j])] = j;
  MotionClip c = to_canonical(s, m, map, {}, path);
  c.meta.source = "zeggs9";
  return c;
}

MotionClip read_motion_file(const std::string& path, const ConvertOptions& opt) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (ext == ".bvh") return read_bvh(path, opt);
  if (ext == ".npz") return read_smplx_npz(path);
  if (ext == ".npy") return read_zeggs9_npy(path);
  throw InputError(path, "unknown motion format \"" + ext + "\" (expected .bvh, .npz (SMPL-X) or .npy (ZEGGS 9-joint))");
}

}  // namespace motus
