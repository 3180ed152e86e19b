// The batch rules without a model: manifest parsing (CSV quoting, BOM, CRLF, JSON types, unknown
// columns, duplicate ids), output lists, the no-replace commit, and the .npz writer read back by
// the runtime's own .npz reader.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "apps/batch/manifest.h"
#include "apps/batch/motion_files.h"
#include "runtime/error.h"
#include "runtime/motion/npy.h"
#include "runtime/motion/skeleton.h"

namespace fs = std::filesystem;
using namespace motus;
using namespace motus::batch;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("motus_test_batch_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

}  // namespace

TEST(Manifest, CsvQuotingBomCrlfAndRelativePaths) {
  const fs::path d = temp_dir("csv");
  write(d / "m.csv",
        "\xEF\xBB\xBF" "audio,id,seed,emotion,outputs\r\n"
        "\"a, b.wav\",first,3,happy,\"bvh,npz\"\r\n"
        "/abs/c.wav,,,,mp4\r\n"
        "\r\n"
        "d.wav,\"say \"\"hi\"\"\",x,,\n");
  const auto items = read_manifest((d / "m.csv").string());
  ASSERT_EQ(items.size(), 3u);
  EXPECT_EQ(items[0].audio, (d / "a, b.wav").string());
  EXPECT_EQ(items[0].id, "first");
  EXPECT_EQ(*items[0].seed, 3u);
  EXPECT_EQ(*items[0].emotion, "happy");
  EXPECT_EQ(items[0].outputs, (std::vector<std::string>{"bvh", "npz"}));
  EXPECT_EQ(items[0].line, 2);
  EXPECT_TRUE(items[0].error.empty());
  EXPECT_EQ(items[1].audio, "/abs/c.wav");
  EXPECT_EQ(items[1].id, "c");  // the audio's stem
  EXPECT_EQ(items[1].outputs, std::vector<std::string>{"mp4"});
  EXPECT_EQ(items[2].line, 5);
  EXPECT_NE(items[2].error.find("seed"), std::string::npos) << items[2].error;
}

TEST(Manifest, UnknownColumnsAndEmptyManifestsAreRefusedWhole) {
  const fs::path d = temp_dir("refuse");
  try {
    read_manifest(write(d / "m.csv", "audio,emtion\nx.wav,happy\n").string());
    FAIL() << "accepted an unknown column";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'emtion' is not a manifest column"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_manifest(write(d / "n.csv", "id\na\n").string()), InputError);
  EXPECT_THROW(read_manifest(write(d / "e.csv", "audio\n\n").string()), InputError);
  EXPECT_THROW(read_manifest(write(d / "j.jsonl", "{\"audio\": \"x.wav\", \"sed\": 1}\n").string()), InputError);
  EXPECT_THROW(read_manifest((d / "missing.csv").string()), InputError);
}

TEST(Manifest, JsonLinesTypesAndDuplicateIds) {
  const fs::path d = temp_dir("jsonl");
  write(d / "m.txt",  // no extension: told apart by its first character
        "# comment\n"
        "{\"audio\": \"a.wav\", \"seed\": 7, \"steps\": 4, \"guidance\": 1.5, \"outputs\": [\"bvh\", \"MP4\"]}\n"
        "{\"audio\": \"sub/a.wav\"}\n"
        "{\"audio\": \"b.wav\", \"seed\": -1}\n"
        "{\"audio\": \"c.wav\", \"steps\": 2.5}\n"
        "not json\n"
        "{\"audio\": \"d.wav\", \"id\": \"../up\"}\n");
  const auto items = read_manifest((d / "m.txt").string());
  ASSERT_EQ(items.size(), 6u);
  EXPECT_TRUE(items[0].error.empty()) << items[0].error;
  EXPECT_EQ(*items[0].seed, 7u);
  EXPECT_EQ(*items[0].steps, 4);
  EXPECT_FLOAT_EQ(*items[0].guidance, 1.5f);
  EXPECT_EQ(items[0].outputs, (std::vector<std::string>{"bvh", "mp4"}));
  EXPECT_NE(items[1].error.find("duplicate id 'a'"), std::string::npos) << items[1].error;
  EXPECT_NE(items[2].error.find("seed"), std::string::npos);
  EXPECT_NE(items[3].error.find("steps"), std::string::npos);
  EXPECT_NE(items[4].error.find("JSON"), std::string::npos);
  EXPECT_NE(items[5].error.find("not a file name"), std::string::npos);
  for (const auto& it : items) EXPECT_EQ(it.error.find('\n'), std::string::npos);
}

TEST(Outputs, ParseAcceptsTheThreeKindsOnly) {
  EXPECT_EQ(parse_outputs("bvh; npz mp4,bvh", "o"), (std::vector<std::string>{"bvh", "npz", "mp4"}));
  EXPECT_THROW(parse_outputs("gif", "o"), InputError);
  EXPECT_THROW(parse_outputs(" ; ", "o"), InputError);
}

TEST(Commit, NeverReplacesAnOutputAnotherWriterCommitted) {
  const fs::path d = temp_dir("commit");
  const std::string final_path = (d / "x.bvh").string();
  const std::string t1 = temp_path_for(final_path), t2 = temp_path_for(final_path);
  EXPECT_NE(t1, t2);
  EXPECT_EQ(fs::path(t1).extension(), ".bvh");
  write(t1, "first");
  write(t2, "second");
  EXPECT_TRUE(commit_file(t1, final_path));
  EXPECT_FALSE(commit_file(t2, final_path));
  std::ifstream in(final_path);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text, "first");
  EXPECT_FALSE(fs::exists(t1));
  EXPECT_FALSE(fs::exists(t2));
}

TEST(Npz, WhatTheWriterWritesTheReaderReads) {
  const fs::path d = temp_dir("npz");
  MotionClip clip;
  clip.resize(3);
  for (int f = 0; f < 3; ++f) {
    clip.root_positions[f] = glm::vec3(0.1f * f, 1.0f, -0.5f);
    clip.rot(f, 5) = glm::normalize(glm::quat(1.0f, 0.1f * f, 0.2f, 0.3f));
  }
  std::vector<FaceWeights> faces(3);
  faces[1].w[0] = 0.75f;
  faces[1].valid = true;
  const std::string p = (d / "m.npz").string();
  write_npz_file(clip, faces, p);
  NpzFile z(p);
  for (const char* k : {"rotations", "root_position", "face", "fps", "bones", "face_names"}) EXPECT_TRUE(z.has(k)) << k;
  const NpyArray rot = z.array("rotations");
  ASSERT_EQ(rot.shape, (std::vector<int64_t>{3, kCanonicalBones, 4}));
  const glm::quat q = clip.rot(2, 5);
  const size_t at = (2 * kCanonicalBones + 5) * 4;
  EXPECT_FLOAT_EQ(static_cast<float>(rot.data[at + 0]), q.x);
  EXPECT_FLOAT_EQ(static_cast<float>(rot.data[at + 3]), q.w);
  const NpyArray root = z.array("root_position");
  EXPECT_FLOAT_EQ(static_cast<float>(root.data[2 * 3 + 0]), 0.2f);
  const NpyArray face = z.array("face");
  ASSERT_EQ(face.shape, (std::vector<int64_t>{3, kFacePresets}));
  EXPECT_FLOAT_EQ(static_cast<float>(face.data[1 * kFacePresets]), 0.75f);
  EXPECT_DOUBLE_EQ(z.array("fps").data.at(0), 30.0);
  // The same motion writes the same bytes (fixed member times).
  const std::string p2 = (d / "m2.npz").string();
  write_npz_file(clip, faces, p2);
  std::ifstream a(p, std::ios::binary), b(p2, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(a)), {}), std::string((std::istreambuf_iterator<char>(b)), {}));
}
