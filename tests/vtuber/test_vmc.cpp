// The VMC sender against a real OSC decoder (liblo's server) on loopback UDP.
#include <gtest/gtest.h>
#include <lo/lo.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "runtime/motion/skeleton.h"
#include "runtime/motion/face_weights.h"
#include "runtime/vtuber/vmc_packet.h"
#include "runtime/vtuber/vmc_pose.h"
#include "runtime/vtuber/vmc_sender.h"
#include "runtime/clock.h"
#include "runtime/error.h"

namespace motus::vtuber {
namespace {

struct Received {
  std::string path, types;
  std::vector<lo_arg> args;  // only i, f (by value)
  std::string name;          // first string argument
};

// A liblo server on an ephemeral loopback port that records every message it decodes.
class Receiver {
 public:
  Receiver() {
    server_ = lo_server_new_with_proto(nullptr, LO_UDP, nullptr);
    EXPECT_NE(server_, nullptr);
    lo_server_add_method(server_, nullptr, nullptr, &Receiver::on_message, this);
  }
  ~Receiver() { lo_server_free(server_); }
  int port() const { return lo_server_get_port(server_); }
  // Receives until `pred` holds or ~5 s of silence pass.
  template <class Pred>
  void pump(Pred pred) {
    for (int idle = 0; idle < 50 && !pred();) idle = lo_server_recv_noblock(server_, 100) > 0 ? 0 : idle + 1;
  }
  std::vector<Received> messages;

 private:
  static int on_message(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* self) {
    Received r{path, types, {}, {}};
    for (int i = 0; i < argc; ++i) {
      if (types[i] == 's' && r.name.empty()) r.name = reinterpret_cast<const char*>(argv[i]);
      if (types[i] == 'f' || types[i] == 'i') {
        // liblo's arguments are only 4-byte aligned: copy the 32-bit value out of the 8-byte union.
        lo_arg a{};
        std::memcpy(&a, argv[i], 4);
        r.args.push_back(a);
      }
    }
    static_cast<Receiver*>(self)->messages.push_back(std::move(r));
    return 0;
  }
  lo_server server_ = nullptr;
};

Pose known_pose() {
  Pose p;
  p.root_position = {0.3f, 0.95f, -0.2f};
  p.rotations.assign(kCanonicalBones, glm::quat(1, 0, 0, 0));
  p.rotations[0] = glm::angleAxis(0.4f, glm::normalize(glm::vec3(0.2f, 1.0f, 0.1f)));
  // Left elbow bent forward about the canonical Y axis (the character's left is +X).
  p.rotations[bone_index("LeftLowerArm")] = glm::angleAxis(1.1f, glm::vec3(0, 1, 0));
  p.rotations[bone_index("RightUpperArm")] = glm::angleAxis(-0.7f, glm::normalize(glm::vec3(1, 0.3f, 0.5f)));
  return p;
}

TEST(VmcPacket, BundlesFitDatagramAndCarryEveryBone) {
  const Skeleton& skel = canonical_skeleton();
  const VmcFrame f = pose_to_vmc(known_pose(), skel, 1.5f);
  const auto datagrams = encode_vmc_frame(f);
  ASSERT_GE(datagrams.size(), 2u);  // 52 bones do not fit one 1200-byte datagram
  size_t messages = 0;
  for (const auto& d : datagrams) {
    EXPECT_LE(d.size(), kVmcMaxDatagram);
    ASSERT_GE(d.size(), 16u);
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(d.data())), "#bundle");
    // Walk the bundle elements: size-prefixed, 4-aligned.
    for (size_t off = 16; off < d.size(); ++messages) {
      const uint32_t n = (uint32_t(d[off]) << 24) | (uint32_t(d[off + 1]) << 16) | (uint32_t(d[off + 2]) << 8) | d[off + 3];
      EXPECT_EQ(n % 4, 0u);
      off += 4 + n;
      ASSERT_LE(off, d.size());
    }
  }
  EXPECT_EQ(messages, skel.bones.size() + 3);  // root + bones + OK + T
}

TEST(VmcPacket, UnbundledIsOneBareMessagePerDatagramInOrder) {
  const Skeleton& skel = canonical_skeleton();
  const VmcFrame f = pose_to_vmc(known_pose(), skel, 1.5f);
  const auto datagrams = encode_vmc_frame(f, kVmcMaxDatagram, false);
  ASSERT_EQ(datagrams.size(), skel.bones.size() + 3);  // root + bones + OK + T, one each
  auto address = [](const std::vector<uint8_t>& d) { return std::string(reinterpret_cast<const char*>(d.data())); };
  for (const auto& d : datagrams) {
    EXPECT_EQ(d.size() % 4, 0u);
    EXPECT_EQ(d[0], '/');  // a message, not "#bundle"
  }
  EXPECT_EQ(address(datagrams.front()), "/VMC/Ext/Root/Pos");
  EXPECT_EQ(address(datagrams[1]), "/VMC/Ext/Bone/Pos");
  EXPECT_EQ(address(datagrams[datagrams.size() - 2]), "/VMC/Ext/OK");
  EXPECT_EQ(address(datagrams.back()), "/VMC/Ext/T");  // last, so a receiver applying on T has it all
}

TEST(VmcPacket, ExpressionsGoAsBlendValThenOneApplyBeforeOkAndT) {
  const Skeleton& skel = canonical_skeleton();
  VmcFrame f = pose_to_vmc(known_pose(), skel, 1.5f);
  for (int i = 0; i < kFacePresets; ++i) f.blends.emplace_back(kFacePresetNames[static_cast<size_t>(i)], 0.1f * i);
  const auto datagrams = encode_vmc_frame(f, kVmcMaxDatagram, false);
  ASSERT_EQ(datagrams.size(), skel.bones.size() + 3 + kFacePresets + 1);
  auto address = [](const std::vector<uint8_t>& d) { return std::string(reinterpret_cast<const char*>(d.data())); };
  const size_t first = 1 + skel.bones.size();
  for (int i = 0; i < kFacePresets; ++i) {
    const auto& d = datagrams[first + static_cast<size_t>(i)];
    ASSERT_EQ(address(d), "/VMC/Ext/Blend/Val");
    lo_message m = lo_message_deserialise(const_cast<uint8_t*>(d.data()), d.size(), nullptr);
    ASSERT_NE(m, nullptr);
    ASSERT_STREQ(lo_message_get_types(m), "sf");
    // liblo's argument pointers point into the message (4-byte aligned): read them as bytes.
    lo_arg** argv = lo_message_get_argv(m);
    EXPECT_STREQ(reinterpret_cast<const char*>(argv[0]), kFacePresetNames[static_cast<size_t>(i)]);
    float value = 0;
    std::memcpy(&value, reinterpret_cast<const void*>(argv[1]), sizeof value);
    EXPECT_FLOAT_EQ(value, 0.1f * i);
    lo_message_free(m);
  }
  EXPECT_EQ(address(datagrams[first + kFacePresets]), "/VMC/Ext/Blend/Apply");
  EXPECT_EQ(address(datagrams[datagrams.size() - 2]), "/VMC/Ext/OK");
  EXPECT_EQ(address(datagrams.back()), "/VMC/Ext/T");
  // Bundled, the same messages still fit the datagram budget; a frame without a face sends none.
  for (const auto& d : encode_vmc_frame(f)) EXPECT_LE(d.size(), kVmcMaxDatagram);
  f.blends.clear();
  EXPECT_EQ(encode_vmc_frame(f, kVmcMaxDatagram, false).size(), skel.bones.size() + 3);
}

TEST(VmcPacket, MirrorConversionIsAReflection) {
  // Mirroring must preserve the rotation's action on mirrored vectors: M R v == R' M v.
  const glm::quat q = glm::angleAxis(0.9f, glm::normalize(glm::vec3(0.3f, -0.5f, 0.8f)));
  const glm::vec3 v(0.2f, 0.7f, -0.4f);
  const glm::vec3 a = to_unity(q * v), b = to_unity(q) * to_unity(v);
  EXPECT_NEAR(glm::length(a - b), 0.0f, 1e-6f);
}

TEST(VmcPacket, TinyBudgetIsRejected) {
  VmcFrame f;
  f.bones.push_back({"LeftThumbIntermediate", {}, glm::quat(1, 0, 0, 0)});
  EXPECT_THROW(encode_vmc_frame(f, 64), std::invalid_argument);
}

TEST(VmcSender, KnownPoseArrivesInUnitySpace) {
  Receiver rx;
  const Skeleton& skel = canonical_skeleton();
  const Pose pose = known_pose();
  {
    VmcSender tx({"127.0.0.1", rx.port(), 60.0, 8});
    tx.push(pose_to_vmc(pose, skel, 2.25f));
    rx.pump([&] { return !rx.messages.empty() && rx.messages.back().path == "/VMC/Ext/T"; });
    // The receiver can see the last datagram before the sender thread counts the frame: join it first.
    tx.close();
    EXPECT_EQ(tx.stats().frames_sent, 1u);
    EXPECT_EQ(tx.stats().send_errors, 0u);
    EXPECT_EQ(tx.stats().refused, 0u);  // a receiver listens: nothing comes back unreachable
  }
  ASSERT_EQ(rx.messages.size(), skel.bones.size() + 3);
  std::map<std::string, Received> bones;
  int roots = 0, oks = 0, ts = 0;
  for (const auto& m : rx.messages) {
    if (m.path == "/VMC/Ext/Bone/Pos" || m.path == "/VMC/Ext/Root/Pos") {
      EXPECT_EQ(m.types, "sfffffff") << m.path;
      ASSERT_EQ(m.args.size(), 7u);
      const float qn = std::sqrt(m.args[3].f * m.args[3].f + m.args[4].f * m.args[4].f +
                                 m.args[5].f * m.args[5].f + m.args[6].f * m.args[6].f);
      EXPECT_NEAR(qn, 1.0f, 1e-5f) << m.name;
      if (m.path == "/VMC/Ext/Root/Pos") {
        ++roots;
        EXPECT_EQ(m.name, "root");
      } else {
        EXPECT_TRUE(bones.emplace(m.name, m).second) << "duplicate " << m.name;
      }
    } else if (m.path == "/VMC/Ext/OK") {
      ++oks;
      EXPECT_EQ(m.types, "i");
      EXPECT_EQ(m.args[0].i, 1);
    } else if (m.path == "/VMC/Ext/T") {
      ++ts;
      EXPECT_EQ(m.types, "f");
      EXPECT_FLOAT_EQ(m.args[0].f, 2.25f);
    } else {
      ADD_FAILURE() << "unexpected path " << m.path;
    }
  }
  EXPECT_EQ(roots, 1);
  EXPECT_EQ(oks, 1);
  EXPECT_EQ(ts, 1);
  EXPECT_EQ(rx.messages.back().path, "/VMC/Ext/T");
  for (const auto& b : skel.bones) EXPECT_TRUE(bones.count(b.name)) << "missing " << b.name;

  // Expected Unity values computed independently of the converter: mirror X of positions,
  // quaternion (x, y, z, w) -> (x, -y, -z, w).
  auto expect_bone = [&](const std::string& name, glm::vec3 pos, glm::quat q) {
    const auto& a = bones.at(name).args;
    EXPECT_NEAR(a[0].f, -pos.x, 1e-6f) << name;
    EXPECT_NEAR(a[1].f, pos.y, 1e-6f) << name;
    EXPECT_NEAR(a[2].f, pos.z, 1e-6f) << name;
    EXPECT_NEAR(a[3].f, q.x, 1e-6f) << name;
    EXPECT_NEAR(a[4].f, -q.y, 1e-6f) << name;
    EXPECT_NEAR(a[5].f, -q.z, 1e-6f) << name;
    EXPECT_NEAR(a[6].f, q.w, 1e-6f) << name;
  };
  expect_bone("Hips", {0, pose.root_position.y, 0}, pose.rotations[0]);
  for (const char* n : {"LeftLowerArm", "RightUpperArm", "LeftUpperArm", "Head"}) {
    const int i = bone_index(n);
    expect_bone(n, skel.bones[i].offset, pose.rotations[i]);
  }
  // The character's left arm lies on Unity's -X.
  EXPECT_LT(bones.at("LeftUpperArm").args[0].f, 0.0f);
  const auto& root = rx.messages.front();
  EXPECT_EQ(root.path, "/VMC/Ext/Root/Pos");
  EXPECT_NEAR(root.args[0].f, -0.3f, 1e-6f);
  EXPECT_NEAR(root.args[1].f, 0.0f, 1e-6f);
  EXPECT_NEAR(root.args[2].f, -0.2f, 1e-6f);
  // The bent left forearm swings the same way (same Z, mirrored X) in both spaces.
  const auto& la = bones.at("LeftLowerArm").args;
  const glm::quat qu(la[6].f, la[3].f, la[4].f, la[5].f);
  const glm::vec3 canon = pose.rotations[bone_index("LeftLowerArm")] * glm::vec3(1, 0, 0);
  const glm::vec3 unity = qu * glm::vec3(-1, 0, 0);
  EXPECT_GT(std::abs(canon.z), 0.5f);
  EXPECT_NEAR(unity.z, canon.z, 1e-5f);
  EXPECT_NEAR(unity.x, -canon.x, 1e-5f);
}

TEST(VmcSender, AbsentReceiverIsHarmless) {
  // Port 9 (discard): nobody listens there, and unlike a just-released ephemeral port no test
  // running in parallel can be handed it (one was, and received these frames).
  VmcSender tx({"127.0.0.1", 9, 240.0, 4});
  const Skeleton& skel = canonical_skeleton();
  for (int i = 0; i < 20; ++i) {
    tx.push(pose_to_vmc(known_pose(), skel, i / 30.0f));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  tx.close();  // drains and joins without hanging
  // The closed port answers "unreachable" on loopback, so the sender can say nobody listens
  // (the CLI warns) instead of reporting a clean run.
  const VmcStats s = tx.stats();
  EXPECT_GT(s.frames_sent, 0u);
  EXPECT_GT(s.refused, 0u);
  EXPECT_EQ(s.send_errors, 0u);
}

TEST(VmcSender, FullQueueDropsOldestWithoutBlocking) {
  Receiver rx;
  const Skeleton& skel = canonical_skeleton();
  VmcStats s;
  {
    VmcSender tx({"127.0.0.1", rx.port(), 1.0, 2});  // 1 Hz: the queue must overflow
    for (int i = 0; i < 50; ++i) tx.push(pose_to_vmc(known_pose(), skel, float(i)));
    s = tx.stats();
    EXPECT_GT(s.dropped, 0u);
  }
  EXPECT_LE(s.frames_sent + s.dropped + s.skipped, 50u);
}

TEST(VmcSender, MeasuresCaptureToSentAndCloseFlushes) {
  Receiver rx;
  const Skeleton& skel = canonical_skeleton();
  VmcSender tx({"127.0.0.1", rx.port(), 60.0, 8});
  const double captured = now_seconds() - 0.25;  // speech heard 250 ms before these frames
  for (int i = 0; i < 5; ++i) {
    VmcFrame f = pose_to_vmc(known_pose(), skel, i / 30.0f);
    f.capture_time = captured;
    f.publish_time = now_seconds();
    tx.push(std::move(f));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  tx.push(pose_to_vmc(known_pose(), skel, 1.0f));  // no times: sent, not measured
  tx.close();
  const VmcStats s = tx.stats();
  EXPECT_EQ(s.frames_sent + s.skipped + s.dropped, 6u);
  // The timeless frame was the newest at close, so it went out; every other sent frame is measured.
  EXPECT_EQ(static_cast<uint64_t>(s.latency.samples) + 1, s.frames_sent);
  EXPECT_GE(s.latency.samples, 1);
  EXPECT_GE(s.latency.p50_ms, 250.0);          // at least the age of the speech
  EXPECT_GE(s.latency.max_ms, s.latency.p50_ms);
  EXPECT_EQ(s.hop.samples, s.latency.samples);
  EXPECT_LT(s.hop.max_ms, s.latency.p50_ms);   // the hop is part of the whole
  tx.push(pose_to_vmc(known_pose(), skel, 2.0f));  // after close: dropped, no thread to send it
  tx.close();                                      // idempotent
  EXPECT_EQ(tx.stats().dropped, s.dropped + 1);
  EXPECT_EQ(tx.stats().frames_sent, s.frames_sent);
  int ts = 0;
  rx.pump([&] {
    ts = 0;
    for (const auto& m : rx.messages) ts += m.path == "/VMC/Ext/T";
    return ts == static_cast<int>(s.frames_sent);
  });
  EXPECT_EQ(ts, static_cast<int>(s.frames_sent));
}

TEST(VmcSender, BadOptionsAreInputErrors) {
  EXPECT_ANY_THROW(VmcSender({"127.0.0.1", 0, 60.0, 8}));
  EXPECT_ANY_THROW(VmcSender({"127.0.0.1", 39539, 0.0, 8}));
  EXPECT_ANY_THROW(VmcSender({"no.such.host.invalid", 39539, 60.0, 8}));
}

}  // namespace
}  // namespace motus::vtuber

#include "runtime/vtuber/vmc_sink.h"

namespace motus::vtuber {
namespace {

TEST(VmcSink, ParsesTargets) {
  EXPECT_EQ(parse_vmc_target("127.0.0.1:40000").port, 40000);
  EXPECT_EQ(parse_vmc_target("example.org").host, "example.org");
  EXPECT_EQ(parse_vmc_target("example.org").port, 39539);
  EXPECT_EQ(parse_vmc_target(":39540").host, "127.0.0.1");
  EXPECT_EQ(parse_vmc_target("[::1]:39541").host, "::1");
  EXPECT_EQ(parse_vmc_target("[::1]:39541").port, 39541);
  EXPECT_THROW(parse_vmc_target("host:port"), ArgumentError);
  EXPECT_THROW(parse_vmc_target("host:70000"), ArgumentError);
}

TEST(VmcSink, PoseSinkSendsEveryPoseAsOneFrame) {
  Receiver rx;
  auto sink = make_vmc_sink("127.0.0.1", rx.port(), 60.0);
  PoseSink& as_sink = *sink;
  for (int i = 0; i < 3; ++i) {
    TimedPose tp;
    tp.frame = i;
    tp.time = i / 30.0;
    tp.pose = known_pose();
    as_sink.on_pose(tp);
    int ts = 0;
    rx.pump([&] {
      ts = 0;
      for (const auto& m : rx.messages) ts += m.path == "/VMC/Ext/T";
      return ts == i + 1;
    });
    EXPECT_EQ(ts, i + 1);
  }
  EXPECT_FLOAT_EQ(rx.messages.back().args[0].f, 2 / 30.0f);
}

}  // namespace
}  // namespace motus::vtuber
