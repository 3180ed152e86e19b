#include "runtime/model/safetensors.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "runtime/error.h"

namespace {

std::string make_file(const std::string& header, const std::vector<uint8_t>& data, uint64_t len_override = ~0ull) {
  // Writers pad the header with spaces to a multiple of 8 so tensor data stays aligned.
  std::string padded = header;
  while (padded.size() % 8) padded += ' ';
  std::string out(8, '\0');
  uint64_t n = len_override == ~0ull ? padded.size() : len_override;
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += padded;
  out.append(reinterpret_cast<const char*>(data.data()), data.size());
  return out;
}

std::vector<uint8_t> floats(std::initializer_list<float> v) {
  std::vector<uint8_t> b(v.size() * 4);
  std::memcpy(b.data(), std::data(v), b.size());
  return b;
}

const char* kGood =
    R"({"__metadata__":{"motus.config":"{}"},"a":{"dtype":"F32","shape":[2,2],"data_offsets":[0,16]},)"
    R"("b":{"dtype":"F32","shape":[1],"data_offsets":[16,20]}})";

motus::SafetensorsFile parse(const std::string& bytes) {
  return motus::SafetensorsFile::from_memory(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "x.safetensors");
}

std::string error_of(const std::string& bytes) {
  try {
    parse(bytes);
  } catch (const motus::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Safetensors, ReadsTensorsAndMetadata) {
  std::string bytes = make_file(kGood, floats({1, 2, 3, 4, 5}));
  auto f = parse(bytes);
  EXPECT_EQ(f.metadata().at("motus.config"), "{}");
  const float* a = f.f32("a", {2, 2});
  EXPECT_EQ(a[3], 4.0f);
  EXPECT_EQ(f.f32("b", {1})[0], 5.0f);
  EXPECT_THROW(f.f32("a", {4}), motus::InputError);
  EXPECT_THROW(f.get("zzz"), motus::InputError);
}

TEST(Safetensors, MapsARealFile) {
  auto path = std::filesystem::temp_directory_path() / "motus_test_st.safetensors";
  {
    std::ofstream o(path, std::ios::binary);
    o << make_file(kGood, floats({1, 2, 3, 4, 5}));
  }
  auto f = motus::SafetensorsFile::open(path.string());
  EXPECT_EQ(f.f32("a", {2, 2})[0], 1.0f);
  std::filesystem::remove(path);
  EXPECT_THROW(motus::SafetensorsFile::open("/nonexistent/model.safetensors"), motus::InputError);
}

TEST(Safetensors, RejectsBadFilesWithClearErrors) {
  auto data = floats({1, 2, 3, 4, 5});
  EXPECT_NE(error_of(std::string("abc")).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(make_file(kGood, data, 1ull << 40)).find("exceeds"), std::string::npos);
  EXPECT_NE(error_of(make_file(kGood, data, 5000)).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(make_file("{not json", data)).find("JSON"), std::string::npos);
  // Data region shorter than the offsets claim.
  EXPECT_NE(error_of(make_file(kGood, floats({1, 2, 3}))).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(make_file(R"({"a":{"dtype":"Q7","shape":[1],"data_offsets":[0,4]}})", data)).find("dtype"),
            std::string::npos);
  EXPECT_NE(error_of(make_file(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,4]}})", data)).find("needs"),
            std::string::npos);
  EXPECT_NE(error_of(make_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                               R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                               data))
                .find("overlap"),
            std::string::npos);
  EXPECT_NE(error_of(make_file(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", data)).find("shape"),
            std::string::npos);
  EXPECT_NE(error_of(make_file(R"([1,2])", data)).find("object"), std::string::npos);
  // Every error names the file.
  EXPECT_EQ(error_of(make_file("{not json", data)).rfind("x.safetensors", 0), 0u);
}
