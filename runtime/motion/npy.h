// Reading NumPy arrays: .npy files and the members of .npz archives (a zip of .npy files, each
// stored or deflated, zip64 as NumPy writes them), so `motus convert` reads BEAT2 and ZEGGS
// captures without Python. Numeric dtypes only (little or big endian floats and integers,
// bool); values come back as double, C order.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace motus {

struct NpyArray {
  std::vector<int64_t> shape;  // empty for a 0-d array (one value)
  std::vector<double> data;    // C order, shape's product values
  int64_t size() const;
  int64_t dim(int i) const { return shape.at(static_cast<size_t>(i)); }
};

// Parses the bytes of one .npy file; throws InputError naming `source` (bad magic, header,
// unsupported dtype such as strings or pickled objects, truncated data).
NpyArray parse_npy(std::string_view bytes, const std::string& source);
NpyArray load_npy(const std::string& path);

class NpzFile {
 public:
  explicit NpzFile(const std::string& path);  // reads the zip directory; throws InputError
  // Member names without the ".npy" suffix, as np.load(...).files lists them.
  const std::vector<std::string>& keys() const { return keys_; }
  bool has(const std::string& key) const;
  NpyArray array(const std::string& key) const;  // throws InputError: missing key, bad member

 private:
  struct Entry {
    std::string key;
    uint16_t method = 0;
    uint64_t compressed = 0, size = 0, header_offset = 0;
  };
  std::string member_bytes(const Entry& e) const;
  std::string path_;
  std::string bytes_;  // the whole archive (motion captures are megabytes, not gigabytes)
  std::vector<Entry> entries_;
  std::vector<std::string> keys_;
};

}  // namespace motus
