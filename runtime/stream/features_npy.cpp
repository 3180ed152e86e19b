#include "runtime/stream/features_npy.h"

#include "runtime/error.h"

#include <bit>
#include <cerrno>
#include <cstring>

namespace motus {

static_assert(std::endian::native == std::endian::little, ".npy is written as little-endian '<f4'");

namespace {
// Magic (6) + version (2) + header length (2) + header text: 128 bytes in all keeps the data
// 64-byte aligned (as numpy does) and leaves room for a 20-digit row count.
constexpr size_t kHeaderBytes = 128;
}  // namespace

NpyRowWriter::NpyRowWriter(const std::string& path, int cols) : path_(path), cols_(cols) {
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) throw RuntimeError(path + ": cannot write: " + std::strerror(errno));
  write_header();
}

NpyRowWriter::~NpyRowWriter() {
  try {
    close();
  } catch (...) {
    // Destructors must not throw; an explicit close() reports the error.
  }
}

void NpyRowWriter::write_header() {
  std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(rows_) + ", " +
                     std::to_string(cols_) + "), }";
  const size_t text_len = kHeaderBytes - 10;
  dict.resize(text_len - 1, ' ');
  dict.push_back('\n');
  unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<unsigned char>(text_len & 0xff),
                           static_cast<unsigned char>(text_len >> 8)};
  if (std::fseek(f_, 0, SEEK_SET) != 0 || std::fwrite(pre, 1, 10, f_) != 10 ||
      std::fwrite(dict.data(), 1, dict.size(), f_) != dict.size())
    throw RuntimeError(path_ + ": write failed: " + std::strerror(errno));
  std::fseek(f_, 0, SEEK_END);
}

void NpyRowWriter::write_rows(const float* rows, int64_t n) {
  const size_t count = static_cast<size_t>(n) * cols_;
  if (count && std::fwrite(rows, sizeof(float), count, f_) != count)
    throw RuntimeError(path_ + ": write failed: " + std::strerror(errno));
  rows_ += n;
}

void NpyRowWriter::close() {
  if (!f_) return;
  std::FILE* f = f_;
  write_header();
  f_ = nullptr;
  if (std::fclose(f) != 0) throw RuntimeError(path_ + ": write failed: " + std::strerror(errno));
}

}  // namespace motus
