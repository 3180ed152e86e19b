#include "apps/batch/motion_files.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include <unistd.h>
#include <zip.h>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/retarget_solver.h"
#include "runtime/motion/skeleton.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_retarget.h"
#include "runtime/render/video.h"

namespace fs = std::filesystem;

namespace motus::batch {

std::string temp_path_for(const std::string& final_path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(final_path);
  const std::string name = "." + p.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter.fetch_add(1)) + p.extension().string();
  return (p.parent_path() / name).string();
}

bool commit_file(const std::string& tmp, const std::string& final_path) {
  // link() fails with EEXIST instead of replacing, on every local and network file system that
  // has hard links; rename() would silently replace a file another worker committed.
  if (::link(tmp.c_str(), final_path.c_str()) == 0) {
    ::unlink(tmp.c_str());
    return true;
  }
  const int err = errno;
  if (err == EEXIST) {
    ::unlink(tmp.c_str());
    return false;
  }
  if (err == EPERM || err == EOPNOTSUPP || err == EXDEV) {  // no hard links here (some FUSE and SMB mounts)
    std::error_code ec;
    if (fs::exists(final_path, ec)) {
      ::unlink(tmp.c_str());
      return false;
    }
    fs::rename(tmp, final_path, ec);
    if (!ec) return true;
  }
  ::unlink(tmp.c_str());
  throw RuntimeError(final_path + ": cannot commit the output (" + std::strerror(err) + ")");
}

void write_bvh_file(const MotionClip& clip, const std::string& path) {
  BvhStreamWriter w(path, clip.fps);
  for (int f = 0; f < clip.frames(); ++f) w.write(clip.pose(f));
  w.close();
}

namespace {

// One .npy member (format 1.0): the header dict padded with spaces to a 64-byte boundary.
std::string npy_bytes(const std::string& descr, const std::vector<size_t>& shape, const void* data, size_t bytes) {
  std::string dims;  // "()", "(52,)", "(540, 52, 4)"
  for (size_t i = 0; i < shape.size(); ++i) dims += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) dims += ",";
  std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  const uint16_t n = static_cast<uint16_t>(header.size());
  out += static_cast<char>(n & 0xff);
  out += static_cast<char>(n >> 8);
  out += header;
  out.append(static_cast<const char*>(data), bytes);
  return out;
}

// Fixed-width little-endian UTF-32 strings, NumPy's '<U{n}' (ASCII names only).
std::string npy_strings(const std::vector<std::string>& names) {
  size_t width = 1;
  for (const auto& s : names) width = std::max(width, s.size());
  std::vector<uint32_t> cells(names.size() * width, 0);
  for (size_t i = 0; i < names.size(); ++i)
    for (size_t c = 0; c < names[i].size(); ++c) cells[i * width + c] = static_cast<unsigned char>(names[i][c]);
  return npy_bytes("<U" + std::to_string(width), {names.size()}, cells.data(), cells.size() * 4);
}

}  // namespace

void write_npz_file(const MotionClip& clip, std::span<const FaceWeights> faces, const std::string& path) {
  const size_t T = static_cast<size_t>(clip.frames()), J = kCanonicalBones, K = kFacePresets;
  std::vector<float> rot(T * J * 4), root(T * 3), face(T * K, 0.0f);
  for (size_t f = 0; f < T; ++f) {
    for (size_t j = 0; j < J; ++j) {
      const glm::quat& q = clip.rot(static_cast<int>(f), static_cast<int>(j));
      float* o = &rot[(f * J + j) * 4];
      o[0] = q.x, o[1] = q.y, o[2] = q.z, o[3] = q.w;
    }
    root[f * 3 + 0] = clip.root_positions[f].x;
    root[f * 3 + 1] = clip.root_positions[f].y;
    root[f * 3 + 2] = clip.root_positions[f].z;
    if (f < faces.size() && faces[f].valid) std::copy(faces[f].w.begin(), faces[f].w.end(), face.begin() + f * K);
  }
  std::vector<std::string> bones, face_names(kFacePresetNames.begin(), kFacePresetNames.end());
  for (const Bone& b : canonical_skeleton().bones) bones.push_back(b.name);
  const double fps = clip.fps;
  const std::vector<std::pair<std::string, std::string>> members = {
      {"rotations.npy", npy_bytes("<f4", {T, J, 4}, rot.data(), rot.size() * 4)},
      {"root_position.npy", npy_bytes("<f4", {T, 3}, root.data(), root.size() * 4)},
      {"face.npy", npy_bytes("<f4", {T, K}, face.data(), face.size() * 4)},
      {"fps.npy", npy_bytes("<f8", {}, &fps, sizeof fps)},
      {"bones.npy", npy_strings(bones)},
      {"face_names.npy", npy_strings(face_names)},
  };
  int err = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  if (!z) throw RuntimeError(path + ": cannot create the .npz (libzip error " + std::to_string(err) + ")");
  for (const auto& [name, bytes] : members) {
    zip_source_t* src = zip_source_buffer(z, bytes.data(), bytes.size(), 0);
    const zip_int64_t i = src ? zip_file_add(z, name.c_str(), src, ZIP_FL_OVERWRITE) : -1;
    if (i < 0) {
      if (src) zip_source_free(src);
      zip_discard(z);
      throw RuntimeError(path + ": cannot add " + name + " to the .npz");
    }
    zip_set_file_compression(z, static_cast<zip_uint64_t>(i), ZIP_CM_STORE, 0);
    // A fixed member time (1980-01-01, the zip epoch): the same motion gives the same bytes, so a
    // retried or re-rendered item can be compared with a clean run.
    zip_file_set_dostime(z, static_cast<zip_uint64_t>(i), 0, (0 << 9) | (1 << 5) | 1, 0);
  }
  // zip_close reads the buffers, which `members` still holds.
  if (zip_close(z) != 0) {
    const std::string why = zip_strerror(z);
    zip_discard(z);
    throw RuntimeError(path + ": cannot write the .npz (" + why + ")");
  }
}

void write_video_file(const MotionClip& clip, std::span<const FaceWeights> faces, const VideoSpec& spec,
                      const std::string& path) {
  render::VideoOptions vo;
  vo.out_video = path;
  vo.width = spec.width;
  vo.height = spec.height;
  vo.audio_path = spec.audio_path;
  vo.faces = faces;
  vo.avatar = spec.avatar;
  if (spec.avatar.empty()) {
    render::render_clip_to_video(clip, vo);
    return;
  }
  // As `motus render --avatar`: solve every frame onto the avatar's proportions (warm-started
  // from the frame before), then render the canonical poses that reproduce the solution.
  const render::Avatar avatar = render::load_avatar(spec.avatar);
  const RetargetSkeleton skel = render::retarget_skeleton(avatar);
  Retargeter solver(skel);
  MotionClip fitted = clip;
  for (int f = 0; f < fitted.frames(); ++f) fitted.set_pose(f, render::canonical_pose_for(skel, solver.solve(clip.pose(f))));
  render::render_clip_to_video(fitted, vo);
}

}  // namespace motus::batch
