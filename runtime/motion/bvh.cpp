#include "runtime/motion/bvh.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <glm/gtx/euler_angles.hpp>

#include "runtime/error.h"

namespace motus {
namespace {

// Values past this magnitude are not motion capture (degrees or centimetres); they are corrupt.
constexpr double kAbsurd = 1e6;
constexpr int kMaxJoints = 1024;

struct Lexer {
  std::string_view text;
  size_t pos = 0;
  int line = 1;
  const std::string& source;

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source, "line " + std::to_string(line) + ": " + what);
  }
  void skip_space() {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) {
      if (text[pos] == '\n') ++line;
      ++pos;
    }
  }
  bool at_end() {
    skip_space();
    return pos >= text.size();
  }
  std::string_view word() {
    skip_space();
    size_t b = pos;
    while (pos < text.size() && !std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
    return text.substr(b, pos - b);
  }
  std::string_view rest_of_line() {
    while (pos < text.size() && (text[pos] == ' ' || text[pos] == '\t')) ++pos;
    size_t b = pos;
    while (pos < text.size() && text[pos] != '\n' && text[pos] != '\r') ++pos;
    std::string_view s = text.substr(b, pos - b);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
  }
  void expect(std::string_view w) {
    auto got = word();
    if (got != w) fail("expected \"" + std::string(w) + "\", found \"" + std::string(got.substr(0, 40)) + "\"");
  }
  double number(const char* what) {
    auto w = word();
    double v = 0;
    auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
    if (ec != std::errc() || p != w.data() + w.size())
      fail(std::string("expected a number for ") + what + ", found \"" + std::string(w.substr(0, 40)) + "\"");
    if (!std::isfinite(v)) fail(std::string("non-finite ") + what);
    if (std::abs(v) > kAbsurd) fail(std::string("absurd ") + what + " " + std::string(w));
    return v;
  }
};

enum ChannelKind { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };

struct Channels {
  std::vector<std::vector<ChannelKind>> per_joint;
};

glm::dvec3 read_offset(Lexer& lx) {
  lx.expect("OFFSET");
  double x = lx.number("OFFSET"), y = lx.number("OFFSET"), z = lx.number("OFFSET");
  return {x, y, z};
}

}  // namespace

BvhData parse_bvh(std::string_view text, const std::string& source) {
  Lexer lx{text, 0, 1, source};
  BvhData out;
  SourceSkeleton& s = out.skeleton;
  Channels ch;
  if (lx.word() != "HIERARCHY") lx.fail("not a BVH file (expected HIERARCHY)");
  auto root_kw = lx.word();
  if (root_kw != "ROOT") lx.fail("expected ROOT, found \"" + std::string(root_kw.substr(0, 40)) + "\"");
  // Iterative descent: a stack of open joints (or End Sites, marked -2).
  std::vector<int> stack;
  auto open_joint = [&](int parent) {
    std::string name(lx.rest_of_line());
    if (name.empty()) lx.fail("joint without a name");
    if (s.size() >= kMaxJoints) lx.fail("more than " + std::to_string(kMaxJoints) + " joints");
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.end_sites.emplace_back();
    lx.expect("{");
    s.offsets.push_back(read_offset(lx));
    lx.expect("CHANNELS");
    auto nw = lx.word();
    int n = -1;
    auto [p, ec] = std::from_chars(nw.data(), nw.data() + nw.size(), n);
    if (ec != std::errc() || p != nw.data() + nw.size() || n < 0 || n > 6)
      lx.fail("joint " + name + ": channel count must be 0..6, found \"" + std::string(nw.substr(0, 20)) + "\"");
    std::vector<ChannelKind> kinds;
    for (int i = 0; i < n; ++i) {
      auto c = lx.word();
      ChannelKind k;
      if (c == "Xposition") k = kXpos;
      else if (c == "Yposition") k = kYpos;
      else if (c == "Zposition") k = kZpos;
      else if (c == "Xrotation") k = kXrot;
      else if (c == "Yrotation") k = kYrot;
      else if (c == "Zrotation") k = kZrot;
      else lx.fail("joint " + name + ": CHANNELS says " + std::to_string(n) + " but \"" + std::string(c.substr(0, 30)) + "\" is not a channel");
      for (auto e : kinds)
        if (e == k) lx.fail("joint " + name + ": channel " + std::string(c) + " repeated");
      kinds.push_back(k);
    }
    ch.per_joint.push_back(kinds);
    stack.push_back(s.size() - 1);
  };
  open_joint(-1);
  while (!stack.empty()) {
    if (lx.at_end()) lx.fail("missing closing brace \"}\" for joint " + s.names[stack.back() >= 0 ? stack.back() : 0]);
    auto w = lx.word();
    if (w == "}") {
      stack.pop_back();
    } else if (w == "JOINT") {
      if (stack.back() < 0) lx.fail("JOINT inside an End Site");
      open_joint(stack.back());
    } else if (w == "End") {
      if (stack.back() < 0) lx.fail("End Site inside an End Site");
      lx.expect("Site");
      int owner = stack.back();
      lx.expect("{");
      s.end_sites[owner] = read_offset(lx);
      lx.expect("}");
    } else if (w == "MOTION") {
      lx.fail("MOTION before the hierarchy is closed: missing \"}\"");
    } else {
      lx.fail("unexpected \"" + std::string(w.substr(0, 40)) + "\" in the hierarchy");
    }
  }
  if (lx.word() != "MOTION") lx.fail("expected MOTION after the hierarchy (extra \"}\"? a second ROOT?)");
  lx.expect("Frames:");
  double nf = lx.number("frame count");
  if (nf != std::floor(nf) || nf < 0) lx.fail("frame count must be a whole number");
  if (nf == 0) lx.fail("zero frames");
  lx.expect("Frame");
  lx.expect("Time:");
  double dt = lx.number("frame time");
  if (!(dt > 1e-5 && dt <= 1.0)) lx.fail("frame time " + std::to_string(dt) + " s is not a plausible frame period");
  const int frames = static_cast<int>(nf);
  size_t nch = 0;
  for (auto& k : ch.per_joint) nch += k.size();
  if (nch == 0) lx.fail("no channels at all");

  SourceMotion& m = out.motion;
  m.fps = 1.0 / dt;
  // Common frame rates are written rounded (0.0333333): snap so that 30 is 30.
  for (double r : {24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 90.0, 100.0, 120.0, 240.0})
    if (std::abs(m.fps - r) < 1e-3 * r) m.fps = r;
  m.frames = frames;
  if (static_cast<size_t>(frames) * nch > text.size()) lx.fail("header says " + std::to_string(frames) + " frames but the file is too short for them");
  m.local.resize(static_cast<size_t>(frames) * s.size());
  m.translation.resize(static_cast<size_t>(frames) * s.size());
  std::vector<double> row(nch);
  for (int f = 0; f < frames; ++f) {
    // one row per line: count values on this line to report row-length errors precisely
    lx.skip_space();
    if (lx.pos >= text.size())
      lx.fail("header says " + std::to_string(frames) + " frames but the data has " + std::to_string(f) + " rows");
    size_t got = 0;
    while (true) {
      while (lx.pos < text.size() && (text[lx.pos] == ' ' || text[lx.pos] == '\t' || text[lx.pos] == '\r')) ++lx.pos;
      if (lx.pos >= text.size() || text[lx.pos] == '\n') break;
      if (got == nch) lx.fail("frame " + std::to_string(f) + " has more than " + std::to_string(nch) + " values");
      row[got++] = lx.number("channel value");
    }
    if (got != nch)
      lx.fail("frame " + std::to_string(f) + " has " + std::to_string(got) + " values, expected " + std::to_string(nch));
    size_t c = 0;
    for (int j = 0; j < s.size(); ++j) {
      glm::dquat q(1, 0, 0, 0);
      glm::dvec3 tr = s.offsets[j];
      for (ChannelKind k : ch.per_joint[j]) {
        double v = row[c++];
        switch (k) {
          case kXpos: tr.x = v; break;
          case kYpos: tr.y = v; break;
          case kZpos: tr.z = v; break;
          case kXrot: q = q * glm::angleAxis(glm::radians(v), glm::dvec3(1, 0, 0)); break;
          case kYrot: q = q * glm::angleAxis(glm::radians(v), glm::dvec3(0, 1, 0)); break;
          case kZrot: q = q * glm::angleAxis(glm::radians(v), glm::dvec3(0, 0, 1)); break;
        }
      }
      m.local[static_cast<size_t>(f) * s.size() + j] = q;
      m.translation[static_cast<size_t>(f) * s.size() + j] = tr;
    }
  }
  if (!lx.at_end())
    lx.fail("header says " + std::to_string(frames) + " frames but the data has more rows");
  return out;
}

BvhData load_bvh(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (text.empty()) throw InputError(path, "empty file");
  return parse_bvh(text, path);
}

MotionClip bvh_to_canonical(const BvhData& bvh, const std::string& source, const ConvertOptions& opt) {
  BoneMap map = auto_map_bones(bvh.skeleton, source, opt.up_axis, opt.up_sign, &bvh.motion);
  ConvertOptions o = opt;
  bool canonical = bvh.skeleton.size() == kCanonicalBones;
  for (int j = 0; canonical && j < kCanonicalBones; ++j) canonical = bvh.skeleton.names[j] == canonical_skeleton().bones[j].name;
  if (canonical) o.snap_twists = false;
  MotionClip c = to_canonical(bvh.skeleton, bvh.motion, map, o, source);
  c.meta.source = "bvh";
  return c;
}

MotionClip read_bvh(const std::string& path, const ConvertOptions& opt) {
  return bvh_to_canonical(load_bvh(path), path, opt);
}

namespace {

constexpr double kCm = 100.0;
// Room for any frame count a 64-bit counter reaches, padded with spaces (parsers split on blanks).
constexpr int kFramesWidth = 20;

std::string bvh_hierarchy() {
  const Skeleton& k = canonical_skeleton();
  std::string o = "HIERARCHY\n";
  char buf[256];
  std::vector<int> open;  // indent stack of joints whose braces are open
  auto indent = [](size_t n) { return std::string(n, '\t'); };
  for (int j = 0; j < k.size(); ++j) {
    const Bone& b = k.bones[j];
    while (!open.empty() && open.back() != b.parent) {
      open.pop_back();
      o += indent(open.size()) + "}\n";
    }
    glm::dvec3 off = glm::dvec3(b.offset) * kCm;
    if (b.parent < 0) off = glm::dvec3(0.0);  // root position comes from the channels
    o += indent(open.size()) + (b.parent < 0 ? "ROOT " : "JOINT ") + b.name + "\n";
    o += indent(open.size()) + "{\n";
    std::snprintf(buf, sizeof buf, "OFFSET %.6f %.6f %.6f\n", off.x, off.y, off.z);
    o += indent(open.size() + 1) + buf;
    o += indent(open.size() + 1) +
         (b.parent < 0 ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                       : "CHANNELS 3 Zrotation Xrotation Yrotation\n");
    open.push_back(j);
    if (k.children(j).empty()) {
      glm::dvec3 tip = b.tip ? glm::dvec3(*b.tip) * kCm : glm::dvec3(0, 1, 0);
      std::snprintf(buf, sizeof buf, "OFFSET %.6f %.6f %.6f\n", tip.x, tip.y, tip.z);
      o += indent(open.size()) + "End Site\n" + indent(open.size()) + "{\n" + indent(open.size() + 1) + buf +
           indent(open.size()) + "}\n";
    }
  }
  while (!open.empty()) {
    open.pop_back();
    o += indent(open.size()) + "}\n";
  }
  return o;
}

std::string frames_field(int64_t n) {
  std::string f = std::to_string(n);
  f.resize(kFramesWidth, ' ');
  return f;
}

std::string frame_time_line(double fps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "Frame Time: %.9f\n", 1.0 / fps);
  return buf;
}

void append_frame(std::string& o, const glm::vec3& root, const glm::quat* rotations) {
  char buf[128];
  glm::dvec3 p = glm::dvec3(root) * kCm;
  std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f", p.x, p.y, p.z);
  o += buf;
  for (int j = 0; j < kCanonicalBones; ++j) {
    double z, x, y;
    glm::extractEulerAngleZXY(glm::dmat4(glm::mat4_cast(glm::dquat(rotations[j]))), z, x, y);
    std::snprintf(buf, sizeof buf, " %.6f %.6f %.6f", glm::degrees(z), glm::degrees(x), glm::degrees(y));
    o += buf;
  }
  o += "\n";
}

}  // namespace

std::string bvh_text(const MotionClip& clip) {
  std::string o = bvh_hierarchy() + "MOTION\nFrames: " + frames_field(clip.frames()) + "\n" + frame_time_line(clip.fps);
  for (int t = 0; t < clip.frames(); ++t) append_frame(o, clip.root_positions[t], &clip.rot(t, 0));
  return o;
}

void write_bvh(const MotionClip& clip, const std::string& path) {
  if (clip.frames() == 0) throw InputError(path, "nothing to write: the clip has no frames");
  BvhStreamWriter w(path, clip.fps);
  Pose p;
  for (int t = 0; t < clip.frames(); ++t) {
    p.root_position = clip.root_positions[t];
    p.rotations.assign(&clip.rot(t, 0), &clip.rot(t, 0) + kCanonicalBones);
    w.write(p);
  }
  w.close();
}

BvhStreamWriter::BvhStreamWriter(const std::string& path, double fps) : path_(path) {
  if (!(fps > 0 && fps <= 1000)) throw InputError(path, "implausible frame rate " + std::to_string(fps));
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) throw RuntimeError(path + ": cannot open for writing");
  const std::string head = bvh_hierarchy() + "MOTION\nFrames: ";
  frames_field_ = static_cast<long>(head.size());
  const std::string all = head + frames_field(0) + "\n" + frame_time_line(fps);
  if (std::fwrite(all.data(), 1, all.size(), f_) != all.size()) {
    std::fclose(f_);
    f_ = nullptr;
    throw RuntimeError(path + ": write failed");
  }
}

BvhStreamWriter::~BvhStreamWriter() {
  if (!f_) return;
  try {
    close();
  } catch (...) {  // a destructor must not throw; close() explicitly to see errors
  }
}

void BvhStreamWriter::write(const Pose& pose) {
  if (!f_) throw RuntimeError(path_ + ": write after close");
  if (pose.rotations.size() != static_cast<size_t>(kCanonicalBones))
    throw RuntimeError(path_ + ": pose has " + std::to_string(pose.rotations.size()) + " rotations, expected " +
                       std::to_string(kCanonicalBones));
  std::string line;
  line.reserve(64 + kCanonicalBones * 36);
  append_frame(line, pose.root_position, pose.rotations.data());
  if (std::fwrite(line.data(), 1, line.size(), f_) != line.size()) throw RuntimeError(path_ + ": write failed");
  ++frames_;
}

void BvhStreamWriter::close() {
  if (!f_) return;
  std::FILE* f = f_;
  f_ = nullptr;
  const std::string n = frames_field(frames_);
  const bool ok = std::fseek(f, frames_field_, SEEK_SET) == 0 && std::fwrite(n.data(), 1, n.size(), f) == n.size();
  const bool closed = std::fclose(f) == 0;
  if (frames_ == 0) {
    std::remove(path_.c_str());
    throw InputError(path_, "nothing to write: no frames");
  }
  if (!ok || !closed) throw RuntimeError(path_ + ": write failed");
}

}  // namespace motus
