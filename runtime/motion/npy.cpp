#include "runtime/motion/npy.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "runtime/error.h"

namespace motus {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <typename T>
T get_le(std::string_view b, size_t at) {
  uint64_t v = 0;
  for (size_t i = sizeof(T); i-- > 0;) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return static_cast<T>(v);
}

// The value of `key` in the header dict: the text after "'key':" up to the next top-level comma.
std::string header_field(const std::string& h, const std::string& key, const std::string& source) {
  for (const char* q : {"'", "\""}) {
    size_t k = h.find(std::string(q) + key + q);
    if (k == std::string::npos) continue;
    size_t c = h.find(':', k);
    if (c == std::string::npos) break;
    size_t b = c + 1;
    while (b < h.size() && std::isspace(static_cast<unsigned char>(h[b]))) ++b;
    size_t e = b;
    int depth = 0;
    for (; e < h.size(); ++e) {
      if (h[e] == '(') ++depth;
      if (h[e] == ')') --depth;
      if ((h[e] == ',' || h[e] == '}') && depth == 0) break;
    }
    return h.substr(b, e - b);
  }
  throw InputError(source, "not a valid .npy header (no '" + key + "')");
}

struct Dtype {
  char kind = 'f';  // f, i, u, b
  int bytes = 8;
  bool big = false;
};

Dtype parse_descr(std::string d, const std::string& source) {
  d.erase(std::remove(d.begin(), d.end(), '\''), d.end());
  d.erase(std::remove(d.begin(), d.end(), '"'), d.end());
  Dtype t;
  if (d.size() < 3) throw InputError(source, "unsupported .npy dtype \"" + d + "\"");
  t.big = d[0] == '>';
  t.kind = d[1];
  t.bytes = std::atoi(d.c_str() + 2);
  const bool ok = ((t.kind == 'f' && (t.bytes == 4 || t.bytes == 8)) ||
                   ((t.kind == 'i' || t.kind == 'u') && (t.bytes == 1 || t.bytes == 2 || t.bytes == 4 || t.bytes == 8)) ||
                   (t.kind == 'b' && t.bytes == 1)) &&
                  (d[0] == '<' || d[0] == '>' || d[0] == '|' || d[0] == '=');
  if (!ok)
    throw InputError(source, "unsupported .npy dtype \"" + d + "\" (numeric arrays only: float32/64, integers, bool)");
  return t;
}

double value_at(const char* p, const Dtype& t) {
  unsigned char buf[8];
  std::memcpy(buf, p, t.bytes);
  const bool swap = t.big != (std::endian::native == std::endian::big);
  if (swap) std::reverse(buf, buf + t.bytes);
  switch (t.kind) {
    case 'f':
      if (t.bytes == 4) {
        float f;
        std::memcpy(&f, buf, 4);
        return f;
      } else {
        double f;
        std::memcpy(&f, buf, 8);
        return f;
      }
    case 'b': return buf[0] ? 1.0 : 0.0;
    case 'i': {
      int64_t v = 0;
      if (t.bytes == 1) v = static_cast<int8_t>(buf[0]);
      if (t.bytes == 2) { int16_t x; std::memcpy(&x, buf, 2); v = x; }
      if (t.bytes == 4) { int32_t x; std::memcpy(&x, buf, 4); v = x; }
      if (t.bytes == 8) { std::memcpy(&v, buf, 8); }
      return static_cast<double>(v);
    }
    default: {
      uint64_t v = 0;
      if (t.bytes == 1) v = buf[0];
      if (t.bytes == 2) { uint16_t x; std::memcpy(&x, buf, 2); v = x; }
      if (t.bytes == 4) { uint32_t x; std::memcpy(&x, buf, 4); v = x; }
      if (t.bytes == 8) { std::memcpy(&v, buf, 8); }
      return static_cast<double>(v);
    }
  }
}

}  // namespace

int64_t NpyArray::size() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

NpyArray parse_npy(std::string_view b, const std::string& source) {
  if (b.size() < 10 || b.substr(0, 6) != std::string_view("\x93NUMPY", 6))
    throw InputError(source, "not a .npy file (bad magic)");
  const int major = static_cast<unsigned char>(b[6]);
  size_t hlen = 0, hstart = 0;
  if (major == 1) {
    hlen = get_le<uint16_t>(b, 8), hstart = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) throw InputError(source, "truncated .npy header");
    hlen = get_le<uint32_t>(b, 8), hstart = 12;
  } else {
    throw InputError(source, "unsupported .npy version " + std::to_string(major));
  }
  if (hstart + hlen > b.size()) throw InputError(source, "truncated .npy header");
  const std::string h(b.substr(hstart, hlen));
  const Dtype t = parse_descr(header_field(h, "descr", source), source);
  const std::string fo = header_field(h, "fortran_order", source);
  const bool fortran = fo.find("True") != std::string::npos;
  std::string sh = header_field(h, "shape", source);
  NpyArray a;
  {
    std::string inner;
    for (char c : sh)
      if (c != '(' && c != ')') inner += c;
    std::stringstream ss(inner);
    std::string item;
    while (std::getline(ss, item, ',')) {
      item.erase(std::remove_if(item.begin(), item.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); }),
                 item.end());
      if (item.empty()) continue;
      char* end = nullptr;
      long long v = std::strtoll(item.c_str(), &end, 10);
      if (*end != '\0' || v < 0) throw InputError(source, "bad .npy shape " + sh);
      a.shape.push_back(v);
    }
  }
  // Overflow-safe element count, bounded by the bytes actually present.
  const size_t avail = b.size() - hstart - hlen;
  uint64_t n = 1;
  for (int64_t d : a.shape) {
    if (d != 0 && n > avail / static_cast<uint64_t>(d) + 1) throw InputError(source, "shape " + sh + " is larger than the file");
    n *= static_cast<uint64_t>(d);
  }
  if (n * t.bytes > avail)
    throw InputError(source, "truncated .npy data: shape " + sh + " needs " + std::to_string(n * t.bytes) + " bytes, " +
                                 std::to_string(avail) + " present");
  a.data.resize(n);
  const char* p = b.data() + hstart + hlen;
  if (!fortran || a.shape.size() < 2) {
    for (uint64_t i = 0; i < n; ++i) a.data[i] = value_at(p + i * t.bytes, t);
  } else {
    // Fortran order: the first index varies fastest; walk the C-order output.
    const size_t nd = a.shape.size();
    std::vector<int64_t> idx(nd, 0), fstride(nd, 1);
    for (size_t k = 1; k < nd; ++k) fstride[k] = fstride[k - 1] * a.shape[k - 1];
    for (uint64_t i = 0; i < n; ++i) {
      int64_t off = 0;
      for (size_t k = 0; k < nd; ++k) off += idx[k] * fstride[k];
      a.data[i] = value_at(p + off * t.bytes, t);
      for (size_t k = nd; k-- > 0;) {
        if (++idx[k] < a.shape[k]) break;
        idx[k] = 0;
      }
    }
  }
  return a;
}

NpyArray load_npy(const std::string& path) {
  std::string b = read_file(path);
  return parse_npy(b, path);
}

// ---- .npz: a zip archive. Only what NumPy writes and common zip tools produce: stored (0) or
// deflated (8) members, zip64 sizes and offsets in the extra field.

NpzFile::NpzFile(const std::string& path) : path_(path), bytes_(read_file(path)) {
  const std::string_view b = bytes_;
  constexpr uint32_t kEocd = 0x06054b50, kCentral = 0x02014b50, kEocd64 = 0x06064b50, kLocator64 = 0x07064b50;
  if (b.size() < 22) throw InputError(path, "not a .npz (zip) file: too short");
  // The end-of-central-directory record sits in the last 64 KiB + 22 bytes (after an optional comment).
  size_t eocd = std::string_view::npos;
  const size_t lo = b.size() > 65557 ? b.size() - 65557 : 0;
  for (size_t i = b.size() - 22 + 1; i-- > lo;)
    if (get_le<uint32_t>(b, i) == kEocd) {
      eocd = i;
      break;
    }
  if (eocd == std::string_view::npos) throw InputError(path, "not a .npz (zip) file: no central directory");
  uint64_t count = get_le<uint16_t>(b, eocd + 10);
  uint64_t cd_offset = get_le<uint32_t>(b, eocd + 16);
  if ((count == 0xFFFF || cd_offset == 0xFFFFFFFF) && eocd >= 20 && get_le<uint32_t>(b, eocd - 20) == kLocator64) {
    const uint64_t e64 = get_le<uint64_t>(b, eocd - 20 + 8);
    if (e64 + 56 > b.size() || get_le<uint32_t>(b, e64) != kEocd64) throw InputError(path, "corrupt zip64 directory");
    count = get_le<uint64_t>(b, e64 + 32);
    cd_offset = get_le<uint64_t>(b, e64 + 48);
  }
  size_t at = cd_offset;
  for (uint64_t i = 0; i < count; ++i) {
    if (at + 46 > b.size() || get_le<uint32_t>(b, at) != kCentral) throw InputError(path, "corrupt zip central directory");
    Entry e;
    e.method = get_le<uint16_t>(b, at + 10);
    e.compressed = get_le<uint32_t>(b, at + 20);
    e.size = get_le<uint32_t>(b, at + 24);
    const size_t nlen = get_le<uint16_t>(b, at + 28), xlen = get_le<uint16_t>(b, at + 30),
                 clen = get_le<uint16_t>(b, at + 32);
    e.header_offset = get_le<uint32_t>(b, at + 42);
    if (at + 46 + nlen + xlen + clen > b.size()) throw InputError(path, "corrupt zip central directory");
    std::string name(b.substr(at + 46, nlen));
    // zip64 extra field (id 1): the 64-bit values, in order, for each 32-bit field that is 0xFFFFFFFF
    for (size_t x = at + 46 + nlen; x + 4 <= at + 46 + nlen + xlen;) {
      const uint16_t id = get_le<uint16_t>(b, x), len = get_le<uint16_t>(b, x + 2);
      if (x + 4 + len > at + 46 + nlen + xlen) break;
      if (id == 1) {
        size_t p = x + 4, end = x + 4 + len;
        for (uint64_t* f : {&e.size, &e.compressed, &e.header_offset})
          if (*f == 0xFFFFFFFF && p + 8 <= end) *f = get_le<uint64_t>(b, p), p += 8;
      }
      x += 4 + len;
    }
    at += 46 + nlen + xlen + clen;
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    e.key = name;
    keys_.push_back(name);
    entries_.push_back(e);
  }
}

bool NpzFile::has(const std::string& key) const {
  return std::find(keys_.begin(), keys_.end(), key) != keys_.end();
}

std::string NpzFile::member_bytes(const Entry& e) const {
  const std::string_view b = bytes_;
  const std::string where = path_ + " member " + e.key;
  if (e.header_offset + 30 > b.size() || get_le<uint32_t>(b, e.header_offset) != 0x04034b50)
    throw InputError(where, "corrupt zip local header");
  const size_t data = e.header_offset + 30 + get_le<uint16_t>(b, e.header_offset + 26) +
                      get_le<uint16_t>(b, e.header_offset + 28);
  if (data > b.size() || e.compressed > b.size() - data) throw InputError(where, "truncated zip member");
  if (e.size > (uint64_t{1} << 34)) throw InputError(where, "member larger than 16 GiB");
  if (e.method == 0) {
    if (e.compressed != e.size) throw InputError(where, "stored member with differing sizes");
    return std::string(b.substr(data, e.size));
  }
  if (e.method != 8)
    throw InputError(where, "unsupported zip compression method " + std::to_string(e.method) + " (stored or deflate only)");
  std::string out(e.size, '\0');
  z_stream zs{};
  if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) throw RuntimeError("zlib: inflateInit2 failed");
  // zlib counts in uInt; members past 4 GiB are fed in pieces.
  size_t in_pos = 0, out_pos = 0;
  int rc = Z_OK;
  while (rc == Z_OK) {
    const size_t in_n = std::min<size_t>(e.compressed - in_pos, std::numeric_limits<uInt>::max());
    const size_t out_n = std::min<size_t>(out.size() - out_pos, std::numeric_limits<uInt>::max());
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(b.data() + data + in_pos));
    zs.avail_in = static_cast<uInt>(in_n);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + out_pos);
    zs.avail_out = static_cast<uInt>(out_n);
    rc = inflate(&zs, Z_NO_FLUSH);
    in_pos += in_n - zs.avail_in;
    out_pos += out_n - zs.avail_out;
    if (rc == Z_OK && zs.avail_in == in_n && zs.avail_out == out_n) rc = Z_BUF_ERROR;  // no progress
  }
  inflateEnd(&zs);
  if (rc != Z_STREAM_END || out_pos != out.size())
    throw InputError(where, "corrupt deflate data (" + std::string(zs.msg ? zs.msg : "size mismatch") + ")");
  return out;
}

NpyArray NpzFile::array(const std::string& key) const {
  for (const Entry& e : entries_)
    if (e.key == key) return parse_npy(member_bytes(e), path_ + " member " + key);
  throw InputError(path_, "no array named '" + key + "'");
}

}  // namespace motus
