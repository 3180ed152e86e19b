#include "runtime/vtuber/vmc_packet.h"

#include <lo/lo_lowlevel.h>

#include <memory>
#include <stdexcept>
#include <string>

namespace motus::vtuber {
namespace {

// OSC bundle header: "#bundle\0" + 8-byte time tag; each element carries a 4-byte size.
constexpr size_t kBundleHeader = 16;
constexpr size_t kElementHeader = 4;

struct Pending {
  std::string path;
  lo_message msg;
};

lo_message transform_message(std::string_view name, const glm::vec3& p, const glm::quat& q) {
  lo_message m = lo_message_new();
  if (!m) throw std::bad_alloc();
  lo_message_add_string(m, std::string(name).c_str());
  for (float v : {p.x, p.y, p.z, q.x, q.y, q.z, q.w}) lo_message_add_float(m, v);
  return m;
}

// Packs messages greedily into bundles under the budget; frees every message it was given.
class BundlePacker {
 public:
  // bundle false: every message is a datagram of its own (receivers that cannot read bundles).
  BundlePacker(size_t max_datagram, bool bundle) : max_(max_datagram), bundle_(bundle) {}
  ~BundlePacker() {
    for (auto& p : pending_) lo_message_free(p.msg);
  }

  void add(std::string path, lo_message m) {
    if (!bundle_) {
      std::unique_ptr<std::remove_pointer_t<lo_message>, void (*)(lo_message)> owned(m, lo_message_free);
      size_t size = lo_message_length(m, path.c_str());
      if (size > max_) throw std::invalid_argument("VMC message " + path + " does not fit a " + std::to_string(max_) + "-byte datagram");
      std::vector<uint8_t> buf(size);
      if (!lo_message_serialise(m, path.c_str(), buf.data(), &size)) throw std::runtime_error("OSC message serialisation failed");
      buf.resize(size);
      out_.push_back(std::move(buf));
      return;
    }
    const size_t len = lo_message_length(m, path.c_str()) + kElementHeader;
    if (kBundleHeader + len > max_) {
      lo_message_free(m);
      throw std::invalid_argument("VMC message " + path + " does not fit a " +
                                  std::to_string(max_) + "-byte datagram");
    }
    if (used_ + len > max_) flush();
    pending_.push_back({std::move(path), m});
    used_ += len;
  }

  std::vector<std::vector<uint8_t>> finish() {
    flush();
    return std::move(out_);
  }

 private:
  void flush() {
    if (pending_.empty()) return;
    lo_timetag now = LO_TT_IMMEDIATE;
    std::unique_ptr<std::remove_pointer_t<lo_bundle>, void (*)(lo_bundle)> b(
        lo_bundle_new(now), lo_bundle_free_recursive);
    if (!b) throw std::bad_alloc();
    // Ownership of each message moves to the bundle once added.
    for (auto& p : pending_) lo_bundle_add_message(b.get(), p.path.c_str(), p.msg);
    pending_.clear();
    size_t size = lo_bundle_length(b.get());
    std::vector<uint8_t> buf(size);
    if (!lo_bundle_serialise(b.get(), buf.data(), &size)) throw std::runtime_error("OSC bundle serialisation failed");
    buf.resize(size);
    out_.push_back(std::move(buf));
    used_ = kBundleHeader;
  }

  size_t max_;
  bool bundle_;
  size_t used_ = kBundleHeader;
  std::vector<Pending> pending_;
  std::vector<std::vector<uint8_t>> out_;
};

}  // namespace

std::vector<std::vector<uint8_t>> encode_vmc_frame(const VmcFrame& frame, size_t max_datagram, bool bundle) {
  BundlePacker packer(max_datagram, bundle);
  packer.add("/VMC/Ext/Root/Pos", transform_message("root", frame.root_position, frame.root_rotation));
  for (const auto& b : frame.bones)
    packer.add("/VMC/Ext/Bone/Pos", transform_message(b.name, b.position, b.rotation));
  for (const auto& [name, value] : frame.blends) {
    lo_message m = lo_message_new();
    lo_message_add_string(m, std::string(name).c_str());
    lo_message_add_float(m, value);
    packer.add("/VMC/Ext/Blend/Val", m);
  }
  if (!frame.blends.empty()) packer.add("/VMC/Ext/Blend/Apply", lo_message_new());
  lo_message ok = lo_message_new();
  lo_message_add_int32(ok, frame.loaded);
  packer.add("/VMC/Ext/OK", ok);
  lo_message t = lo_message_new();
  lo_message_add_float(t, frame.time);
  packer.add("/VMC/Ext/T", t);
  return packer.finish();
}

}  // namespace motus::vtuber
