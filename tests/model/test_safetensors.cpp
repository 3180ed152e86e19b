#include "runtime/model/safetensors.h"

#include <gtest/gtest.h>

#include <cmath>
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

TEST(Safetensors, WidensHalfPrecisionTensorsExactly) {
  // 1, -2, 65504 (largest half), 2^-24 (smallest subnormal), 3 * 2^-24 (subnormal), -0, +inf, 0.1 (rounded)
  const std::vector<uint16_t> h = {0x3c00, 0xc000, 0x7bff, 0x0001, 0x0003, 0x8000, 0x7c00, 0x2e66};
  std::vector<uint8_t> data(h.size() * 2 + 1);  // one byte in: the data is deliberately misaligned
  std::memcpy(data.data() + 1, h.data(), h.size() * 2);
  const std::string header = R"({"pad":{"dtype":"U8","shape":[1],"data_offsets":[0,1]},)"
                             R"("h":{"dtype":"F16","shape":[2,4],"data_offsets":[1,17]}})";
  std::string bytes = make_file(header, data);
  auto f = parse(bytes);
  const std::vector<float> v = f.f16_as_f32("h", {2, 4});
  ASSERT_EQ(v.size(), 8u);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], -2.0f);
  EXPECT_EQ(v[2], 65504.0f);
  EXPECT_EQ(v[3], std::ldexp(1.0f, -24));
  EXPECT_EQ(v[4], 3 * std::ldexp(1.0f, -24));
  EXPECT_TRUE(v[5] == 0.0f && std::signbit(v[5]));
  EXPECT_TRUE(std::isinf(v[6]) && v[6] > 0);
  EXPECT_NEAR(v[7], 0.1f, 1e-4f);
  EXPECT_THROW(f.f16_as_f32("h", {8}), motus::InputError);   // other shape
  EXPECT_THROW(f.f16_as_f32("pad", {1}), motus::InputError);  // other dtype
  EXPECT_THROW(f.f32("h", {2, 4}), motus::InputError);        // F16 is not F32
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
