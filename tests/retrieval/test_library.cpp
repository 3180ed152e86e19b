// The conversational motion library on real capture from ../shared/data (a small subset, built
// at run time: ZEGGS may never be committed in any form): build, load, provenance, the window
// search (a window of the library finds itself; an excluded take is never returned), and the
// loader's one-line refusals of damaged files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/motion/representation.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/library_build.h"
#include "runtime/retrieval/motion_descriptor.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"

namespace fs = std::filesystem;
using namespace motus;

namespace {

const fs::path kShared = fs::path(MOTUS_SOURCE_DIR) / ".." / "shared" / "data";

// A data folder of four takes: a BEAT2 take with speech, the BEAT2 motion-only take at 20 fps,
// and a ZEGGS take with its mirror (one group), motion only (their wavs are left out to stay fast).
class LibraryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(kShared / "paired" / "beat2" / "2_scott_0_2_2.npz")) return;
    dir_ = new fs::path(fs::temp_directory_path() / ("motus_lib_test_" + std::to_string(::getpid())));
    fs::create_directories(*dir_ / "beat2");
    fs::create_directories(*dir_ / "zeggs");
    for (auto [from, to] : {std::pair{"paired/beat2/2_scott_0_2_2.npz", "beat2/2_scott_0_2_2.npz"},
                            {"paired/beat2/2_scott_0_2_2.wav", "beat2/2_scott_0_2_2.wav"},
                            {"motion/beat2/2_scott_0_85_85.npz", "beat2/2_scott_0_85_85.npz"},
                            {"paired/zeggs/001_Neutral_0_x_1_0.npy", "zeggs/001_Neutral_0_x_1_0.npy"},
                            {"paired/zeggs/001_Neutral_0_mirror_x_1_0.npy", "zeggs/001_Neutral_0_mirror_x_1_0.npy"},
                            {"motion/cmu/131_01.bvh", "zeggs/131_01.bvh"}})  // not conversational: ignored
      fs::copy_file(kShared / from, *dir_ / to);  // copies, not links: Windows (Wine) runs this too
    file_ = new std::string((*dir_ / "lib.safetensors").string());
    LibraryBuildOptions o;
    o.data = dir_->string();
    summary_ = new LibraryBuildSummary(build_library(o, *file_));
  }
  static void TearDownTestSuite() {
    if (dir_) fs::remove_all(*dir_);
  }
  void SetUp() override {
    if (!dir_) GTEST_SKIP() << "no shared data at " << kShared;
    lib_ = Library::load(*file_);
  }
  int take(const std::string& name) const {
    for (int i = 0; i < static_cast<int>(lib_->takes().size()); ++i)
      if (lib_->takes()[i].name == name) return i;
    ADD_FAILURE() << "no take " << name;
    return -1;
  }
  // The library file with its header JSON changed by `edit` (the data region kept as it is).
  std::string with_header(const std::string& name, const std::function<void(nlohmann::json&)>& edit) const {
    std::ifstream in(*file_, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    nlohmann::json h = nlohmann::json::parse(bytes.substr(8, n));
    edit(h);
    std::string text = h.dump();
    text.append((8 - (text.size() + 8) % 8) % 8, ' ');
    const uint64_t m = text.size();
    const std::string out = (*dir_ / name).string();
    std::ofstream o(out, std::ios::binary);
    o.write(reinterpret_cast<const char*>(&m), 8);
    o << text << bytes.substr(8 + n);
    return out;
  }
  // The library file with one float of `tensor` (row, col) overwritten.
  std::string with_value(const std::string& name, const std::string& tensor, int64_t row, int col, float v) const {
    std::ifstream in(*file_, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    uint64_t n = 0;
    std::memcpy(&n, bytes.data(), 8);
    const nlohmann::json h = nlohmann::json::parse(bytes.substr(8, n));
    const int64_t cols = h[tensor]["shape"].size() > 1 ? h[tensor]["shape"][1].get<int64_t>() : 1;
    const size_t at = 8 + n + h[tensor]["data_offsets"][0].get<size_t>() + (row * cols + col) * 4;
    std::memcpy(bytes.data() + at, &v, 4);
    const std::string out = (*dir_ / name).string();
    std::ofstream(out, std::ios::binary) << bytes;
    return out;
  }
  static std::string load_error(const std::string& path) {
    try {
      Library::load(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  void expect_refused(const std::string& path, const std::string& says) const {
    const std::string e = load_error(path);
    EXPECT_NE(e.find(path), std::string::npos) << e;
    EXPECT_NE(e.find(says), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << "one line: " << e;
  }
  static fs::path* dir_;
  static std::string* file_;
  static LibraryBuildSummary* summary_;
  std::unique_ptr<Library> lib_;
};
fs::path* LibraryTest::dir_ = nullptr;
std::string* LibraryTest::file_ = nullptr;
LibraryBuildSummary* LibraryTest::summary_ = nullptr;

TEST_F(LibraryTest, HoldsEveryConversationalTakeWithProvenance) {
  ASSERT_EQ(lib_->takes().size(), 4u);  // the CMU take is not conversational
  EXPECT_EQ(summary_->takes, 4);
  EXPECT_EQ(summary_->speech_takes, 1);
  EXPECT_EQ(lib_->speakers(), (std::vector<std::string>{"beat2_scott", "zeggs_actress"}));
  const LibraryTake& t22 = lib_->takes()[take("2_scott_0_2_2")];
  EXPECT_TRUE(t22.has_speech());
  EXPECT_EQ(t22.licence, "CC-BY-NC-4.0");
  EXPECT_EQ(t22.file, "beat2/2_scott_0_2_2.npz");
  EXPECT_EQ(t22.frames, 1804);  // the motion is shorter than its wav: the speech is cut to it
  const LibraryTake& mirror = lib_->takes()[take("001_Neutral_0_mirror_x_1_0")];
  EXPECT_EQ(mirror.group, "001_Neutral_0_x_1_0");
  EXPECT_EQ(mirror.licence, "CC-BY-NC-ND-4.0");
  EXPECT_EQ(mirror.speaker, "zeggs_actress");
  EXPECT_FALSE(mirror.has_speech());
  EXPECT_DOUBLE_EQ(mirror.source_fps, 60.0);
  const LibraryTake& t85 = lib_->takes()[take("2_scott_0_85_85")];
  EXPECT_DOUBLE_EQ(t85.source_fps, 20.0);
  EXPECT_EQ(lib_->takes_named("001_Neutral_0_x_1_0").size(), 2u);
}

TEST_F(LibraryTest, MotionAndSpeechAreTheImportersAndTheFeatures) {
  // A take packed after others: its rows are exactly what the importer, the resampler and the
  // encoder give for its file.
  const int i = take("2_scott_0_85_85");
  const MotionClip clip = resample_clip(read_motion_file((kShared / "motion/beat2/2_scott_0_85_85.npz").string()), 30);
  const std::vector<float> rep = encode(clip);
  const auto got = lib_->motion(i);
  ASSERT_EQ(got.size(), rep.size());
  EXPECT_TRUE(std::equal(rep.begin(), rep.end(), got.begin()));
  const int s = take("2_scott_0_2_2");
  const std::vector<float> pcm = load_audio_16k((kShared / "paired/beat2/2_scott_0_2_2.wav").string());
  const std::vector<float> f = extract_features(pcm.data(), pcm.size());
  const auto sp = lib_->speech(s);
  ASSERT_EQ(sp.size(), static_cast<size_t>(1804) * kFeatureDim);
  EXPECT_TRUE(std::equal(sp.begin(), sp.end(), f.begin()));
  EXPECT_TRUE(lib_->speech(take("2_scott_0_85_85")).empty());
}

TEST_F(LibraryTest, AWindowOfTheLibraryFindsItself) {
  for (const auto& [name, start] : {std::pair{"2_scott_0_2_2", 700}, {"001_Neutral_0_mirror_x_1_0", 1234}, {"2_scott_0_85_85", 0}}) {
    const int i = take(name);
    const float* rep = lib_->motion(i).data() + static_cast<size_t>(start) * kRepDim;
    const std::vector<float> d = motion_descriptors(rep, 32, 30);
    WindowQuery q;
    q.descriptors = d.data();
    q.frames = 32;
    q.k = 3;
    const auto m = lib_->search(q);
    ASSERT_EQ(m.size(), 3u);
    EXPECT_EQ(m[0].take, i) << name;
    EXPECT_EQ(m[0].start, start) << name;
    EXPECT_LT(m[0].distance, 1e-3f) << name;
    EXPECT_LE(m[0].distance, m[1].distance);
    EXPECT_LE(m[1].distance, m[2].distance);
    // Distinct places: the same first match, then nothing within min_gap of another in its take.
    q.min_gap = 16;
    q.k = 6;
    const auto distinct = lib_->search(q);
    ASSERT_EQ(distinct.size(), 6u);
    EXPECT_EQ(distinct[0].take, i);
    EXPECT_EQ(distinct[0].start, start);
    for (size_t a = 0; a < distinct.size(); ++a)
      for (size_t b = a + 1; b < distinct.size(); ++b) {
        EXPECT_LE(distinct[a].distance, distinct[b].distance);
        if (distinct[a].take == distinct[b].take) EXPECT_GE(std::abs(distinct[a].start - distinct[b].start), 16) << name;
      }
    // ... which is the greedy pass over every window of the library, nearest first.
    q.min_gap = 0;
    q.k = static_cast<int>(lib_->frames());
    std::vector<WindowMatch> greedy;
    for (const WindowMatch& c : lib_->search(q))
      if (greedy.size() < 6 && std::none_of(greedy.begin(), greedy.end(), [&](const WindowMatch& o) {
            return o.take == c.take && std::abs(o.start - c.start) < 16;
          }))
        greedy.push_back(c);
    ASSERT_EQ(greedy.size(), distinct.size());
    for (size_t a = 0; a < greedy.size(); ++a) {
      EXPECT_EQ(greedy[a].take, distinct[a].take) << name << " " << a;
      EXPECT_EQ(greedy[a].start, distinct[a].start) << name << " " << a;
    }
    // Left out with its whole group, the take (and a mirror of it) never comes back.
    q.exclude = lib_->takes_named(lib_->takes()[i].group);
    q.k = 50;
    for (const WindowMatch& w : lib_->search(q)) {
      EXPECT_EQ(std::find(q.exclude.begin(), q.exclude.end(), w.take), q.exclude.end()) << name;
      EXPECT_GT(w.distance, 1e-3f) << name;
    }
    // One speaker: only that speaker's takes.
    q.exclude.clear();
    q.speaker = "zeggs_actress";
    for (const WindowMatch& w : lib_->search(q)) EXPECT_EQ(lib_->takes()[w.take].speaker, "zeggs_actress");
  }
}

TEST_F(LibraryTest, ASpeechWindowFindsItself) {
  const int i = take("2_scott_0_2_2");
  WindowQuery q;
  q.on = MatchOn::Speech;
  q.descriptors = lib_->speech(i).data() + static_cast<size_t>(300) * kFeatureDim;
  q.frames = 60;
  const auto m = lib_->search(q);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].take, i);
  EXPECT_EQ(m[0].start, 300);
  EXPECT_LT(m[0].distance, 1e-2f);
}

TEST_F(LibraryTest, BadQueriesAreRefused) {
  std::vector<float> d(10 * kMotionDescriptorDim, 0.0f);
  WindowQuery q;
  q.descriptors = d.data();
  q.frames = 1;  // the first frame's velocity needs the frame before
  EXPECT_THROW(lib_->search(q), InputError);
  q.frames = 10;
  q.speaker = "nobody";
  EXPECT_THROW(lib_->search(q), InputError);
  q.speaker.clear();
  d[5] = NAN;
  EXPECT_THROW(lib_->search(q), InputError);
}

TEST_F(LibraryTest, BuildExcludesAGroupAndRefusesUnknownNames) {
  LibraryBuildOptions o;
  o.data = dir_->string();
  o.exclude = {"001_Neutral_0_x_1_0"};
  const std::string out = (*dir_ / "no_zeggs.safetensors").string();
  EXPECT_EQ(build_library(o, out).takes, 2);
  const auto lib = Library::load(out);
  for (const auto& t : lib->takes()) EXPECT_EQ(t.speaker, "beat2_scott");
  EXPECT_EQ(lib->excluded(), o.exclude);
  o.exclude = {"2_scott_0_9_9"};
  EXPECT_THROW(build_library(o, out), ArgumentError);
  o.exclude.clear();
  o.licences = {"CC-BY-NC-4.0"};
  EXPECT_EQ(build_library(o, out).takes, 2);
  o.licences = {"MIT"};
  EXPECT_THROW(build_library(o, out), ArgumentError);
}

TEST_F(LibraryTest, FindsTakesInAReleaseLayout) {
  // BEAT2 as published: motion in smplxflame_30/, its speech in the sibling wave16k/.
  const fs::path rel = *dir_ / "release" / "beat_english_v2.0.0";
  fs::create_directories(rel / "smplxflame_30");
  fs::create_directories(rel / "wave16k");
  fs::copy_file(kShared / "paired/beat2/2_scott_0_2_2.npz", rel / "smplxflame_30" / "2_scott_0_2_2.npz",
                fs::copy_options::overwrite_existing);
  fs::copy_file(kShared / "paired/beat2/2_scott_0_2_2.wav", rel / "wave16k" / "2_scott_0_2_2.wav",
                fs::copy_options::overwrite_existing);
  const auto takes = find_conversational_takes((*dir_ / "release").string());
  ASSERT_EQ(takes.size(), 1u);
  EXPECT_EQ(takes[0].speaker, "beat2_scott");
  EXPECT_EQ(takes[0].motion_rel, "beat_english_v2.0.0/smplxflame_30/2_scott_0_2_2.npz");
  EXPECT_EQ(takes[0].speech_rel, "beat_english_v2.0.0/wave16k/2_scott_0_2_2.wav");
}

TEST_F(LibraryTest, DamagedFilesAreRefusedInOneLine) {
  {
    const std::string cut = (*dir_ / "truncated.safetensors").string();
    fs::copy_file(*file_, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, fs::file_size(cut) / 2);
    expect_refused(cut, "truncated");
  }
  expect_refused(with_header("v9.safetensors", [](auto& h) { h["__metadata__"]["motus.library_version"] = "9"; }),
                 "library format version 9, this runtime reads 1");
  expect_refused(with_header("nover.safetensors", [](auto& h) { h["__metadata__"].erase("motus.library_version"); }),
                 "not a motus library");
  expect_refused(with_header("rep.safetensors",
                             [](auto& h) {
                               auto lib = nlohmann::json::parse(h["__metadata__"]["motus.library"].template get<std::string>());
                               lib["rep_dim"] = 300;
                               h["__metadata__"]["motus.library"] = lib.dump();
                             }),
                 "rep_dim is 300, this runtime needs 316");
  expect_refused(with_header("frames.safetensors",
                             [](auto& h) {
                               auto lib = nlohmann::json::parse(h["__metadata__"]["motus.library"].template get<std::string>());
                               lib["takes"][0]["frames"] = lib["takes"][0]["frames"].template get<int>() + 1;
                               h["__metadata__"]["motus.library"] = lib.dump();
                             }),
                 "expected");
  expect_refused(with_value("nan.safetensors", "motion", 1000, 40, NAN), "tensor 'motion' has a non-finite value at row 1000");
  expect_refused(with_value("big.safetensors", "motion", 10, 3, 50.0f), "is outside");
  expect_refused(with_value("speechnan.safetensors", "speech", 5, 2, INFINITY), "tensor 'speech' has a non-finite value");
  expect_refused(with_value("index.safetensors", "index.motion", 1, 7, 3.0f), "does not match the motion of take");
  expect_refused((*dir_ / "missing.safetensors").string(), "cannot open");
}

}  // namespace
