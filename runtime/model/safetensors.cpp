#include "runtime/model/safetensors.h"

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#else
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "runtime/error.h"

namespace motus {

namespace {
struct DTypeName {
  const char* name;
  DType type;
  size_t size;
};
constexpr DTypeName kDTypes[] = {
    {"F32", DType::F32, 4}, {"F16", DType::F16, 2}, {"BF16", DType::BF16, 2}, {"F64", DType::F64, 8},
    {"I64", DType::I64, 8}, {"I32", DType::I32, 4}, {"I16", DType::I16, 2},   {"I8", DType::I8, 1},
    {"U8", DType::U8, 1},   {"BOOL", DType::BOOL, 1},
};
}  // namespace

size_t dtype_size(DType d) {
  for (auto& e : kDTypes)
    if (e.type == d) return e.size;
  return 0;
}
const char* dtype_name(DType d) {
  for (auto& e : kDTypes)
    if (e.type == d) return e.name;
  return "?";
}

int64_t TensorView::numel() const {
  int64_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

std::string shape_str(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

#ifdef _WIN32
// Windows: a read-only file mapping (the view outlives the handles, which are closed at once).
SafetensorsFile SafetensorsFile::open(const std::string& path) {
  SafetensorsFile f;
  f.path_ = path;
  const std::wstring wpath = std::filesystem::path(path).wstring();
  HANDLE file = CreateFileW(wpath.c_str(), GENERIC_READ, FILE_SHARE_READ, nullptr, OPEN_EXISTING,
                            FILE_ATTRIBUTE_NORMAL, nullptr);
  if (file == INVALID_HANDLE_VALUE) {
    const DWORD e = GetLastError();
    throw InputError(path, std::string("cannot open model file: ") +
                               (e == ERROR_FILE_NOT_FOUND || e == ERROR_PATH_NOT_FOUND ? "No such file or directory"
                                                                                        : "Windows error " + std::to_string(e)));
  }
  LARGE_INTEGER sz{};
  if (GetFileType(file) != FILE_TYPE_DISK || !GetFileSizeEx(file, &sz)) {
    CloseHandle(file);
    throw InputError(path, "not a regular file");
  }
  f.size_ = static_cast<size_t>(sz.QuadPart);
  if (f.size_ < 8) {
    CloseHandle(file);
    throw InputError(path, "truncated safetensors file (" + std::to_string(f.size_) + " bytes, need at least 8)");
  }
  HANDLE mapping = CreateFileMappingW(file, nullptr, PAGE_READONLY, 0, 0, nullptr);
  CloseHandle(file);
  void* p = mapping ? MapViewOfFile(mapping, FILE_MAP_READ, 0, 0, 0) : nullptr;
  if (mapping) CloseHandle(mapping);
  if (!p) throw InputError(path, "cannot map model file: Windows error " + std::to_string(GetLastError()));
  f.base_ = static_cast<const uint8_t*>(p);
  f.owns_mapping_ = true;
  f.parse();  // on throw, ~SafetensorsFile unmaps
  return f;
}
#else
SafetensorsFile SafetensorsFile::open(const std::string& path) {
  SafetensorsFile f;
  f.path_ = path;
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, std::string("cannot open model file: ") + std::strerror(errno));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path, "not a regular file");
  }
  f.size_ = static_cast<size_t>(st.st_size);
  if (f.size_ < 8) {
    ::close(fd);
    throw InputError(path, "truncated safetensors file (" + std::to_string(f.size_) + " bytes, need at least 8)");
  }
  void* p = mmap(nullptr, f.size_, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) throw InputError(path, std::string("cannot map model file: ") + std::strerror(errno));
  f.base_ = static_cast<const uint8_t*>(p);
  f.owns_mapping_ = true;
  f.parse();  // on throw, ~SafetensorsFile unmaps
  return f;
}
#endif

SafetensorsFile SafetensorsFile::from_memory(const uint8_t* bytes, size_t size, const std::string& label) {
  SafetensorsFile f;
  f.path_ = label;
  f.base_ = bytes;
  f.size_ = size;
  if (size < 8) throw InputError(label, "truncated safetensors file (" + std::to_string(size) + " bytes, need at least 8)");
  f.parse();
  return f;
}

SafetensorsFile::SafetensorsFile(SafetensorsFile&& o) noexcept { *this = std::move(o); }
SafetensorsFile& SafetensorsFile::operator=(SafetensorsFile&& o) noexcept {
  std::swap(path_, o.path_);
  std::swap(base_, o.base_);
  std::swap(size_, o.size_);
  std::swap(owns_mapping_, o.owns_mapping_);
  std::swap(metadata_, o.metadata_);
  std::swap(tensors_, o.tensors_);
  return *this;
}
SafetensorsFile::~SafetensorsFile() {
#ifdef _WIN32
  if (owns_mapping_ && base_) UnmapViewOfFile(base_);
#else
  if (owns_mapping_ && base_) munmap(const_cast<uint8_t*>(base_), size_);
#endif
}

void SafetensorsFile::parse() {
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | base_[i];
  if (n > kMaxHeaderBytes)
    throw InputError(path_, "safetensors header of " + std::to_string(n) + " bytes exceeds the " +
                                std::to_string(kMaxHeaderBytes) + "-byte limit (corrupt or not a safetensors file)");
  if (n > size_ - 8)
    throw InputError(path_, "truncated safetensors file: header says " + std::to_string(n) + " bytes, file has " +
                                std::to_string(size_ - 8) + " after the length");
  const char* hdr = reinterpret_cast<const char*>(base_ + 8);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(hdr, hdr + n);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path_, std::string("safetensors header is not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw InputError(path_, "safetensors header is not a JSON object");
  const uint8_t* data = base_ + 8 + n;
  const uint64_t data_size = size_ - 8 - n;

  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    const auto& v = it.value();
    if (key == "__metadata__") {
      if (!v.is_object()) throw InputError(path_, "__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) throw InputError(path_, "__metadata__ value '" + m.key() + "' is not a string");
        metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + key + "': ";
    if (!v.is_object()) throw InputError(path_, where + "entry is not an object");
    if (!v.contains("dtype") || !v["dtype"].is_string()) throw InputError(path_, where + "missing dtype");
    if (!v.contains("shape") || !v["shape"].is_array()) throw InputError(path_, where + "missing shape");
    if (!v.contains("data_offsets") || !v["data_offsets"].is_array() || v["data_offsets"].size() != 2)
      throw InputError(path_, where + "data_offsets must be [begin, end]");
    TensorView t;
    t.name = key;
    const std::string dt = v["dtype"].get<std::string>();
    size_t esize = 0;
    for (auto& e : kDTypes)
      if (dt == e.name) {
        t.dtype = e.type;
        esize = e.size;
      }
    if (!esize) throw InputError(path_, where + "unsupported dtype '" + dt + "'");
    uint64_t numel = 1;
    for (auto& d : v["shape"]) {
      if (!d.is_number_unsigned()) throw InputError(path_, where + "shape entries must be non-negative integers");
      uint64_t s = d.get<uint64_t>();
      if (s > (1ull << 40) || (s && numel > std::numeric_limits<uint64_t>::max() / 8 / s))
        throw InputError(path_, where + "shape is absurdly large");
      numel *= s;
      t.shape.push_back(static_cast<int64_t>(s));
    }
    const auto& off = v["data_offsets"];
    if (!off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      throw InputError(path_, where + "data_offsets must be non-negative integers");
    uint64_t b = off[0].get<uint64_t>(), e = off[1].get<uint64_t>();
    if (b > e) throw InputError(path_, where + "data_offsets begin > end");
    if (e > data_size)
      throw InputError(path_, where + "data ends at byte " + std::to_string(e) + " but the data region has " +
                                  std::to_string(data_size) + " (truncated file?)");
    if (e - b != numel * esize)
      throw InputError(path_, where + "shape " + shape_str(t.shape) + " of " + dt + " needs " +
                                  std::to_string(numel * esize) + " bytes, offsets give " + std::to_string(e - b));
    t.data = data + b;
    t.bytes = e - b;
    ranges.emplace_back(b, e);
    tensors_.emplace(key, std::move(t));
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) throw InputError(path_, "tensor data regions overlap");
}

const TensorView& SafetensorsFile::get(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) throw InputError(path_, "missing tensor '" + name + "'");
  return it->second;
}

const float* SafetensorsFile::f32(const std::string& name, const std::vector<int64_t>& shape) const {
  const TensorView& t = get(name);
  if (t.dtype != DType::F32)
    throw InputError(path_, "tensor '" + name + "' is " + dtype_name(t.dtype) + ", expected F32");
  if (t.shape != shape)
    throw InputError(path_, "tensor '" + name + "' has shape " + shape_str(t.shape) + ", expected " + shape_str(shape));
  if (reinterpret_cast<uintptr_t>(t.data) % alignof(float) != 0)
    throw InputError(path_, "tensor '" + name + "' data is not 4-byte aligned");
  return reinterpret_cast<const float*>(t.data);
}

namespace {

// IEEE 754 binary16 -> binary32, exact for every value (subnormals, infinities, NaN included).
float half_to_float(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1fu, mant = h & 0x3ffu, bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else if (exp != 0) {
    bits = sign | ((exp + 112u) << 23) | (mant << 13);
  } else if (mant == 0) {
    bits = sign;
  } else {  // subnormal: normalise
    exp = 113;
    while (!(mant & 0x400u)) {
      mant <<= 1;
      --exp;
    }
    bits = sign | (exp << 23) | ((mant & 0x3ffu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

}  // namespace

std::vector<float> SafetensorsFile::f16_as_f32(const std::string& name, const std::vector<int64_t>& shape) const {
  const TensorView& t = get(name);
  if (t.dtype != DType::F16)
    throw InputError(path_, "tensor '" + name + "' is " + dtype_name(t.dtype) + ", expected F16");
  if (t.shape != shape)
    throw InputError(path_, "tensor '" + name + "' has shape " + shape_str(t.shape) + ", expected " + shape_str(shape));
  std::vector<float> out(static_cast<size_t>(t.numel()));
  for (size_t i = 0; i < out.size(); ++i) {
    uint16_t h;
    std::memcpy(&h, t.data + 2 * i, sizeof h);  // no alignment assumed
    out[i] = half_to_float(h);
  }
  return out;
}

}  // namespace motus
