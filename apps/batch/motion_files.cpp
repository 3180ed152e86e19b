#include "apps/batch/motion_files.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include <zlib.h>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/skeleton.h"
#include "runtime/render/avatar.h"
#include "runtime/render/avatar_retarget.h"
#include "runtime/render/video.h"

#ifdef _WIN32
#include <process.h>
#define motus_getpid _getpid
#else
#include <unistd.h>
#define motus_getpid ::getpid
#endif

namespace fs = std::filesystem;

namespace motus::batch {

std::string temp_path_for(const std::string& final_path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(final_path);
  const std::string name = "." + p.stem().string() + ".tmp-" + std::to_string(motus_getpid()) + "-" +
                           std::to_string(counter.fetch_add(1)) + p.extension().string();
  return (p.parent_path() / name).string();
}

bool commit_file(const std::string& tmp, const std::string& final_path) {
  // A hard link fails when the name exists instead of replacing it, on every local and network
  // file system that has hard links (NTFS too); a rename would silently replace a file another
  // worker committed.
  std::error_code ec;
  fs::create_hard_link(tmp, final_path, ec);
  if (!ec) {
    fs::remove(tmp, ec);
    return true;
  }
  if (fs::exists(final_path)) {
    fs::remove(tmp, ec);
    return false;
  }
  // No hard links here (some FUSE and SMB mounts): an existence check, then a rename.
  const std::string why = ec.message();
  fs::rename(tmp, final_path, ec);
  if (!ec) return true;
  fs::remove(tmp, ec);
  throw RuntimeError(final_path + ": cannot commit the output (" + why + ")");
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

void put16(std::string& o, unsigned v) {
  o += static_cast<char>(v & 0xff);
  o += static_cast<char>((v >> 8) & 0xff);
}
void put32(std::string& o, uint32_t v) {
  put16(o, v & 0xffff);
  put16(o, v >> 16);
}

// A zip of uncompressed ("stored") members, the layout np.savez writes and np.load reads: local
// headers, data, a central directory. Member times are fixed (1980-01-01, the zip epoch), so the
// same motion gives the same bytes and a retried item can be compared with a clean run. Written
// here rather than through a zip library because it is this small and the Windows build then needs
// nothing beyond zlib's CRC-32. Members stay under 4 GiB (no zip64): a clip of 10 hours is 400 MB.
void write_stored_zip(const std::string& path, const std::vector<std::pair<std::string, std::string>>& members) {
  std::string central, out;
  for (const auto& member : members) {
    const std::string& name = member.first;  // not a structured binding: clang 14 cannot capture one
    const std::string& bytes = member.second;
    if (bytes.size() >= 0xffffffffu || out.size() >= 0xffffffffu) throw InputError(path, "motion too long for an .npz");
    const uint32_t crc = static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
    const uint32_t offset = static_cast<uint32_t>(out.size());
    auto header = [&](std::string& o, bool central_entry) {
      put32(o, central_entry ? 0x02014b50 : 0x04034b50);
      if (central_entry) put16(o, 20);  // made by
      put16(o, 20);                     // version needed
      put16(o, 0);                      // flags
      put16(o, 0);                      // stored
      put16(o, 0);                      // time 00:00
      put16(o, (0 << 9) | (1 << 5) | 1);  // date 1980-01-01
      put32(o, crc);
      put32(o, static_cast<uint32_t>(bytes.size()));
      put32(o, static_cast<uint32_t>(bytes.size()));
      put16(o, static_cast<unsigned>(name.size()));
      put16(o, 0);  // extra
      if (central_entry) {
        put16(o, 0);  // comment
        put16(o, 0);  // disk
        put16(o, 0);  // internal attributes
        put32(o, 0);  // external attributes
        put32(o, offset);
      }
      o += name;
    };
    header(out, false);
    out += bytes;
    header(central, true);
  }
  const uint32_t dir_offset = static_cast<uint32_t>(out.size());
  out += central;
  put32(out, 0x06054b50);
  put16(out, 0);
  put16(out, 0);
  put16(out, static_cast<unsigned>(members.size()));
  put16(out, static_cast<unsigned>(members.size()));
  put32(out, static_cast<uint32_t>(central.size()));
  put32(out, dir_offset);
  put16(out, 0);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw RuntimeError(path + ": cannot write (" + std::strerror(errno) + ")");
  const bool ok = std::fwrite(out.data(), 1, out.size(), f) == out.size();
  if (std::fclose(f) != 0 || !ok) throw RuntimeError(path + ": cannot write the .npz");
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
  write_stored_zip(path, members);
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
  // Onto the avatar's proportions, as `motus render --avatar` does.
  MotionClip fitted = clip;
  render::fit_clip_to_avatar(fitted, render::retarget_skeleton(render::load_avatar(spec.avatar)));
  render::render_clip_to_video(fitted, vo);
}

}  // namespace motus::batch
