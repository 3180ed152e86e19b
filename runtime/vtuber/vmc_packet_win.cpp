// Windows: the VMC frame encoder without liblo (its Debian source is not fetchable for this
// suite, and the encoder needs only OSC 1.0's writing side: int32, float32 and string arguments,
// bundles with the "immediately" time tag). Same packing as vmc_packet.cpp on Linux: messages
// go greedily into bundles under the budget, in order; tests/windows checks the stream a VMC
// receiver decodes from motus.exe.
#include <cstring>
#include <stdexcept>
#include <string>

#include "runtime/vtuber/vmc_packet.h"

namespace motus::vtuber {
namespace {

constexpr size_t kBundleHeader = 16;  // "#bundle\0" + 8-byte time tag
constexpr size_t kElementHeader = 4;  // each element's big-endian size

void put_u32(std::vector<uint8_t>& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<uint8_t>(v >> s));
}
// A string with its terminating NUL, padded to a multiple of 4 bytes.
void put_string(std::vector<uint8_t>& b, std::string_view s) {
  b.insert(b.end(), s.begin(), s.end());
  const size_t pad = 4 - s.size() % 4;
  b.insert(b.end(), pad, 0);
}

// One OSC message: the address, the type tags, the arguments.
class Message {
 public:
  explicit Message(std::string address) : address_(std::move(address)) {}
  Message& str(std::string_view s) {
    tags_ += 's';
    put_string(args_, s);
    return *this;
  }
  Message& f32(float v) {
    tags_ += 'f';
    uint32_t u;
    std::memcpy(&u, &v, 4);
    put_u32(args_, u);
    return *this;
  }
  Message& i32(int32_t v) {
    tags_ += 'i';
    put_u32(args_, static_cast<uint32_t>(v));
    return *this;
  }
  const std::string& address() const { return address_; }
  std::vector<uint8_t> bytes() const {
    std::vector<uint8_t> b;
    put_string(b, address_);
    put_string(b, tags_);
    b.insert(b.end(), args_.begin(), args_.end());
    return b;
  }

 private:
  std::string address_, tags_ = ",";
  std::vector<uint8_t> args_;
};

Message transform_message(const char* address, std::string_view name, const glm::vec3& p, const glm::quat& q) {
  Message m(address);
  m.str(name);
  for (float v : {p.x, p.y, p.z, q.x, q.y, q.z, q.w}) m.f32(v);
  return m;
}

class BundlePacker {
 public:
  BundlePacker(size_t max_datagram, bool bundle) : max_(max_datagram), bundle_(bundle) {}

  void add(const Message& m) {
    std::vector<uint8_t> msg = m.bytes();
    const size_t len = msg.size() + (bundle_ ? kElementHeader : 0);
    if ((bundle_ ? kBundleHeader : 0) + len > max_)
      throw std::invalid_argument("VMC message " + m.address() + " does not fit a " + std::to_string(max_) +
                                  "-byte datagram");
    if (!bundle_) {
      out_.push_back(std::move(msg));
      return;
    }
    if (!open_.empty() && open_.size() + len > max_) flush();
    if (open_.empty()) {
      put_string(open_, "#bundle");
      put_u32(open_, 0);
      put_u32(open_, 1);  // time tag 1: "immediately"
    }
    put_u32(open_, static_cast<uint32_t>(msg.size()));
    open_.insert(open_.end(), msg.begin(), msg.end());
  }

  std::vector<std::vector<uint8_t>> finish() {
    flush();
    return std::move(out_);
  }

 private:
  void flush() {
    if (!open_.empty()) out_.push_back(std::move(open_));
    open_.clear();
  }

  size_t max_;
  bool bundle_;
  std::vector<uint8_t> open_;
  std::vector<std::vector<uint8_t>> out_;
};

}  // namespace

std::vector<std::vector<uint8_t>> encode_vmc_frame(const VmcFrame& frame, size_t max_datagram, bool bundle) {
  BundlePacker packer(max_datagram, bundle);
  packer.add(transform_message("/VMC/Ext/Root/Pos", "root", frame.root_position, frame.root_rotation));
  for (const auto& b : frame.bones) packer.add(transform_message("/VMC/Ext/Bone/Pos", b.name, b.position, b.rotation));
  for (const auto& [name, value] : frame.blends) packer.add(Message("/VMC/Ext/Blend/Val").str(name).f32(value));
  if (!frame.blends.empty()) packer.add(Message("/VMC/Ext/Blend/Apply"));
  packer.add(Message("/VMC/Ext/OK").i32(frame.loaded));
  packer.add(Message("/VMC/Ext/T").f32(static_cast<float>(frame.time)));
  return packer.finish();
}

}  // namespace motus::vtuber
