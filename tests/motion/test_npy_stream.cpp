// NumPy readers (.npy, .npz stored and deflated, written here with zlib as NumPy does) and the
// streaming BVH writer.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "runtime/error.h"
#include "runtime/motion/bvh.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/npy.h"

using namespace motus;

namespace {

std::string npy_bytes(const std::string& descr, const std::string& shape, const std::string& data, bool fortran = false) {
  std::string h = "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': " + shape + ", }";
  while ((10 + h.size() + 1) % 64) h += ' ';
  h += '\n';
  std::string b = "\x93NUMPY";
  b += '\x01';
  b += '\x00';
  b += static_cast<char>(h.size() & 0xff);
  b += static_cast<char>(h.size() >> 8);
  return b + h + data;
}

template <typename T>
std::string raw(std::initializer_list<T> v) {
  std::string s;
  for (T x : v) s.append(reinterpret_cast<const char*>(&x), sizeof(T));
  return s;
}

void put16(std::string& s, uint32_t v) { s += static_cast<char>(v & 0xff), s += static_cast<char>((v >> 8) & 0xff); }
void put32(std::string& s, uint32_t v) { put16(s, v & 0xffff), put16(s, v >> 16); }

// A minimal zip (what np.savez / np.savez_compressed write, without zip64).
std::string zip(const std::vector<std::pair<std::string, std::string>>& members, bool compress) {
  std::string out, central;
  for (const auto& [name, data] : members) {
    std::string body = data;
    if (compress) {
      z_stream zs{};
      deflateInit2(&zs, 6, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
      body.assign(deflateBound(&zs, data.size()), '\0');
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
      zs.avail_in = data.size();
      zs.next_out = reinterpret_cast<Bytef*>(body.data());
      zs.avail_out = body.size();
      deflate(&zs, Z_FINISH);
      body.resize(zs.total_out);
      deflateEnd(&zs);
    }
    const uint32_t crc = crc32(0, reinterpret_cast<const Bytef*>(data.data()), data.size());
    const uint32_t offset = out.size();
    put32(out, 0x04034b50), put16(out, 20), put16(out, 0), put16(out, compress ? 8 : 0), put32(out, 0);
    put32(out, crc), put32(out, body.size()), put32(out, data.size()), put16(out, name.size()), put16(out, 0);
    out += name + body;
    put32(central, 0x02014b50), put16(central, 20), put16(central, 20), put16(central, 0);
    put16(central, compress ? 8 : 0), put32(central, 0), put32(central, crc), put32(central, body.size());
    put32(central, data.size()), put16(central, name.size()), put16(central, 0), put16(central, 0);
    put16(central, 0), put16(central, 0), put32(central, 0), put32(central, offset);
    central += name;
  }
  const uint32_t cd = out.size();
  out += central;
  put32(out, 0x06054b50), put16(out, 0), put16(out, 0), put16(out, members.size()), put16(out, members.size());
  put32(out, central.size()), put32(out, cd), put16(out, 0);
  return out;
}

std::string write_tmp(const std::string& name, const std::string& bytes) {
  std::string p = ::testing::TempDir() + name;
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Npy, ParsesDtypesShapesAndFortranOrder) {
  NpyArray a = parse_npy(npy_bytes("<f4", "(2, 3)", raw<float>({1, 2, 3, 4, 5, 6})), "a.npy");
  ASSERT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a.data, (std::vector<double>{1, 2, 3, 4, 5, 6}));
  // Fortran order: column-major bytes come back in C order.
  NpyArray f = parse_npy(npy_bytes("<f8", "(2, 3)", raw<double>({1, 4, 2, 5, 3, 6}), true), "f.npy");
  EXPECT_EQ(f.data, (std::vector<double>{1, 2, 3, 4, 5, 6}));
  NpyArray s = parse_npy(npy_bytes("<i8", "()", raw<int64_t>({20})), "s.npy");
  EXPECT_TRUE(s.shape.empty());
  EXPECT_EQ(s.data, (std::vector<double>{20}));
  NpyArray i = parse_npy(npy_bytes("<i4", "(3,)", raw<int32_t>({-1, 0, 7})), "i.npy");
  EXPECT_EQ(i.data, (std::vector<double>{-1, 0, 7}));
}

TEST(Npy, BadInputGivesOneLineErrors) {
  EXPECT_NE(error_of([] { parse_npy("PK\x03\x04 not numpy", "x.npy"); }).find("bad magic"), std::string::npos);
  EXPECT_NE(error_of([] { parse_npy(npy_bytes("<U9", "()", std::string(36, 'a')), "x.npy"); }).find("unsupported .npy dtype"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_npy(npy_bytes("|O", "()", ""), "x.npy"); }).find("unsupported"), std::string::npos);
  const std::string trunc = error_of([] { parse_npy(npy_bytes("<f8", "(1000, 9, 7)", raw<double>({1, 2})), "x.npy"); });
  EXPECT_NE(trunc.find("larger than the file"), std::string::npos) << trunc;
  EXPECT_NE(error_of([] { parse_npy(npy_bytes("<f4", "(3,)", raw<float>({1, 2})), "x.npy"); }).find("truncated"),
            std::string::npos);
}

TEST(Npz, ReadsStoredAndDeflatedMembers) {
  for (bool deflate : {false, true}) {
    std::string a = npy_bytes("<f4", "(2, 2)", raw<float>({1.5f, -2, 3, 4}));
    std::string b = npy_bytes("<i8", "()", raw<int64_t>({30}));
    std::string p = write_tmp(deflate ? "d.npz" : "s.npz", zip({{"poses.npy", a}, {"mocap_frame_rate.npy", b}}, deflate));
    NpzFile z(p);
    EXPECT_EQ(z.keys(), (std::vector<std::string>{"poses", "mocap_frame_rate"}));
    EXPECT_EQ(z.array("poses").data, (std::vector<double>{1.5, -2, 3, 4}));
    EXPECT_EQ(z.array("mocap_frame_rate").data[0], 30);
    EXPECT_NE(error_of([&] { z.array("trans"); }).find("no array named 'trans'"), std::string::npos);
    // Not SMPL-X: one line naming what is missing.
    const std::string e = error_of([&] { read_smplx_npz(p); });
    EXPECT_NE(e.find("no 'trans'"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos);
    std::remove(p.c_str());
  }
  std::string p = write_tmp("junk.npz", "this is not a zip archive at all, just some text");
  EXPECT_NE(error_of([&] { NpzFile z(p); }).find("not a .npz"), std::string::npos);
  std::remove(p.c_str());
}

TEST(Npz, SmplxShapeAndZeggsShapeErrors) {
  std::string bad = npy_bytes("<f8", "(2, 9, 6)", std::string(2 * 9 * 6 * 8, '\0'));
  std::string p = write_tmp("z.npy", bad);
  EXPECT_NE(error_of([&] { read_zeggs9_npy(p); }).find("(T,9,7)"), std::string::npos);
  std::remove(p.c_str());
  std::string poses = npy_bytes("<f4", "(2, 160)", std::string(2 * 160 * 4, '\0'));
  std::string trans = npy_bytes("<f4", "(2, 3)", std::string(2 * 3 * 4, '\0'));
  p = write_tmp("x.npz", zip({{"poses.npy", poses}, {"trans.npy", trans}}, false));
  EXPECT_NE(error_of([&] { read_smplx_npz(p); }).find("expected poses (T,165)"), std::string::npos);
  std::remove(p.c_str());
  EXPECT_NE(error_of([] { read_motion_file("clip.fbx"); }).find("unknown motion format"), std::string::npos);
}

TEST(BvhStream, MatchesWholeClipTextAndPatchesFrameCount) {
  MotionClip c = read_bvh(std::string(MOTUS_TEST_DATA) + "/motion/cmu_131_01_60f.bvh");
  const std::string p = ::testing::TempDir() + "motus_stream.bvh";
  {
    BvhStreamWriter w(p, c.fps);
    for (int t = 0; t < c.frames(); ++t) w.write(c.pose(t));
    EXPECT_EQ(w.frames(), c.frames());
    w.close();
  }
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), bvh_text(c));
  MotionClip d = read_bvh(p);
  EXPECT_EQ(d.frames(), c.frames());
  std::remove(p.c_str());
  // No frames: no file, and an error saying so.
  EXPECT_NE(error_of([&] {
              BvhStreamWriter w(p, 30);
              w.close();
            }).find("no frames"),
            std::string::npos);
  EXPECT_FALSE(std::ifstream(p).good());
}
