// Streams a (T, 109) float32 .npy to disk as frames arrive: the header is written with a
// placeholder row count and patched on close, so memory does not grow with the input length.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>

namespace motus {

class NpyRowWriter {
 public:
  NpyRowWriter(const std::string& path, int cols);  // throws RuntimeError if it cannot write
  ~NpyRowWriter();                                   // closes (patching the header) if still open
  NpyRowWriter(const NpyRowWriter&) = delete;
  NpyRowWriter& operator=(const NpyRowWriter&) = delete;

  void write_rows(const float* rows, int64_t n);
  void close();
  int64_t rows() const { return rows_; }

 private:
  void write_header();
  std::string path_;
  int cols_;
  int64_t rows_ = 0;
  std::FILE* f_ = nullptr;
};

}  // namespace motus
