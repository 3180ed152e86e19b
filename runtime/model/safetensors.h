// A read-only, memory-mapped safetensors file: 8-byte little-endian header length, a JSON
// header {name: {dtype, shape, data_offsets:[begin,end]}, "__metadata__": {str: str}}, then the
// tensor bytes. Everything is validated at open (header size and JSON, dtype names, shape
// products, offsets inside the data region and not overlapping) so that later reads are plain
// pointer arithmetic. Every problem is an InputError naming the file.
#pragma once
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace motus {

enum class DType { F32, F16, BF16, F64, I64, I32, I16, I8, U8, BOOL };
size_t dtype_size(DType d);
const char* dtype_name(DType d);

struct TensorView {
  std::string name;
  DType dtype = DType::F32;
  std::vector<int64_t> shape;
  const uint8_t* data = nullptr;  // inside the mapping; valid while the file is open
  size_t bytes = 0;
  int64_t numel() const;
};

class SafetensorsFile {
 public:
  // Header JSON larger than this is refused before it is parsed (the format's own limit).
  static constexpr uint64_t kMaxHeaderBytes = 100ull << 20;

  static SafetensorsFile open(const std::string& path);
  // Same validation over bytes already in memory (used by the fuzzer); `bytes` must outlive it.
  static SafetensorsFile from_memory(const uint8_t* bytes, size_t size, const std::string& label);

  SafetensorsFile(SafetensorsFile&&) noexcept;
  SafetensorsFile& operator=(SafetensorsFile&&) noexcept;
  SafetensorsFile(const SafetensorsFile&) = delete;
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;
  ~SafetensorsFile();

  const std::string& path() const { return path_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::map<std::string, TensorView>& tensors() const { return tensors_; }
  bool has(const std::string& name) const { return tensors_.count(name) != 0; }
  // Throws InputError if missing.
  const TensorView& get(const std::string& name) const;
  // F32 tensor with exactly this shape, else InputError naming the tensor and what differs.
  const float* f32(const std::string& name, const std::vector<int64_t>& shape) const;
  // An F16 tensor with exactly this shape, widened to float32 (half-precision storage keeps large
  // models' files small); InputError as f32() if it is missing, another dtype or another shape.
  std::vector<float> f16_as_f32(const std::string& name, const std::vector<int64_t>& shape) const;

 private:
  SafetensorsFile() = default;
  void parse();

  std::string path_;
  const uint8_t* base_ = nullptr;
  size_t size_ = 0;
  bool owns_mapping_ = false;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, TensorView> tensors_;
};

std::string shape_str(const std::vector<int64_t>& shape);

// One tensor to write: `data` holds numel * dtype_size(dtype) bytes, little-endian.
struct TensorOut {
  std::string name;
  DType dtype = DType::F32;
  std::vector<int64_t> shape;
  const void* data = nullptr;
};

// Writes a safetensors file that SafetensorsFile::open reads back: tensors in the given order,
// the header padded so every tensor starts 8-byte aligned. Written to a temporary beside `path`
// and renamed, so a reader never sees half a file. RuntimeError when it cannot be written.
void write_safetensors(const std::string& path, const std::map<std::string, std::string>& metadata,
                       const std::vector<TensorOut>& tensors);

}  // namespace motus
