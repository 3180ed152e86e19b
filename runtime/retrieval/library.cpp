#include "runtime/retrieval/library.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <mutex>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "runtime/contract.h"
#include "runtime/error.h"
#include "runtime/motion/representation.h"
#include "runtime/motion/skeleton.h"
#include "runtime/retrieval/library_format.h"
#include "runtime/retrieval/motion_descriptor.h"

namespace motus {

namespace {

using Json = nlohmann::json;

const std::set<std::string> kKnownHeader = {"fps",           "rep_dim",     "representation_version", "skeleton_version",
                                            "features_version", "feature_dim", "descriptor", "takes",
                                            "attribution",   "built_by",    "excluded"};
const std::set<std::string> kKnownTake = {"name",   "group",      "source", "file",   "speech",
                                          "speaker", "style",     "licence", "parts", "source_fps",
                                          "frames", "offset",     "speech_offset"};

template <typename T>
T field(const Json& j, const char* key, const std::string& where, const std::string& path) {
  if (!j.contains(key)) throw InputError(path, where + " is missing '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const Json::exception&) {
    throw InputError(path, where + " field '" + key + "' has the wrong type");
  }
}

void check_contract(const Json& h, const std::string& path) {
  auto need = [&](const char* key, const std::string& want) {
    const Json& v = h.at(key);
    const std::string got = v.is_string() ? v.get<std::string>() : v.dump();
    if (got != want)
      throw InputError(path, std::string("motus.library ") + key + " is " + got + ", this runtime needs " + want +
                                 " (a library built by another motus version; run `motus library build` again)");
  };
  for (const char* k : {"fps", "rep_dim", "representation_version", "skeleton_version", "features_version", "feature_dim"})
    if (!h.contains(k)) throw InputError(path, std::string("motus.library is missing '") + k + "'");
  need("fps", std::to_string(kFeatureFps));
  need("rep_dim", std::to_string(kRepDim));
  need("representation_version", std::to_string(kRepresentationVersion));
  need("skeleton_version", std::to_string(canonical_skeleton().version));
  need("features_version", std::to_string(kFeaturesVersion));
  need("feature_dim", std::to_string(kFeatureDim));
}

// Every value finite and inside `bound` (in magnitude); names the first bad row.
void check_values(const float* v, int64_t rows, int cols, const std::string& tensor, const std::string& path,
                  const std::vector<float>& bound) {
  for (int64_t r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const float x = v[r * cols + c];
      if (!std::isfinite(x))
        throw InputError(path, "tensor '" + tensor + "' has a non-finite value at row " + std::to_string(r) +
                                   ", column " + std::to_string(c));
      if (std::fabs(x) > bound[c])
        throw InputError(path, "tensor '" + tensor + "' value " + std::to_string(x) + " at row " + std::to_string(r) +
                                   ", column " + std::to_string(c) + " is outside +-" + std::to_string(bound[c]));
    }
}

}  // namespace

std::unique_ptr<Library> Library::load(const std::string& path) { return from_file(SafetensorsFile::open(path)); }

std::shared_ptr<const Library> Library::load_shared(const std::string& path) {
  static std::mutex mu;
  static std::map<std::string, std::pair<std::filesystem::file_time_type, std::weak_ptr<const Library>>> cache;
  std::error_code ec;
  const std::string key = std::filesystem::weakly_canonical(path, ec).string();
  const auto stamp = std::filesystem::last_write_time(path, ec);
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(key);
  if (it != cache.end() && it->second.first == stamp)
    if (auto lib = it->second.second.lock()) return lib;
  std::shared_ptr<const Library> lib = load(path);
  cache[key] = {stamp, lib};
  return lib;
}

std::unique_ptr<Library> Library::from_file(SafetensorsFile f) {
  const std::string path = f.path();
  auto vit = f.metadata().find(kLibraryVersionKey);
  if (vit == f.metadata().end())
    throw InputError(path, std::string("not a motus library (no ") + kLibraryVersionKey + " metadata)");
  if (vit->second != std::to_string(kLibraryFormatVersion))
    throw InputError(path, "library format version " + vit->second + ", this runtime reads " +
                               std::to_string(kLibraryFormatVersion));
  auto hit = f.metadata().find(kLibraryHeaderKey);
  if (hit == f.metadata().end()) throw InputError(path, std::string("library has no ") + kLibraryHeaderKey + " metadata");
  Json h;
  try {
    h = Json::parse(hit->second);
  } catch (const Json::exception& e) {
    throw InputError(path, std::string("motus.library is not valid JSON: ") + e.what());
  }
  if (!h.is_object()) throw InputError(path, "motus.library is not a JSON object");
  for (auto it = h.begin(); it != h.end(); ++it)
    if (!kKnownHeader.count(it.key()))
      throw InputError(path, "motus.library has unknown field '" + it.key() + "' (built by a newer motus?)");
  check_contract(h, path);
  const Json want_descriptor = {{"bones", kEvalBones}, {"sample_stride", kSampleStride}};
  if (!h.contains("descriptor") || h.at("descriptor") != want_descriptor)
    throw InputError(path, "motus.library descriptor is " + (h.contains("descriptor") ? h.at("descriptor").dump() : "missing") +
                               ", this runtime needs " + want_descriptor.dump());

  std::unique_ptr<Library> lib(new Library(std::move(f)));
  lib->built_by_ = field<std::string>(h, "built_by", "motus.library", path);
  lib->excluded_ = field<std::vector<std::string>>(h, "excluded", "motus.library", path);
  const Json& takes = h.contains("takes") ? h.at("takes") : Json();
  if (!takes.is_array()) throw InputError(path, "motus.library 'takes' is missing or not a list");
  if (takes.empty()) throw InputError(path, "library holds no takes");
  std::set<std::string> names;
  for (size_t i = 0; i < takes.size(); ++i) {
    const Json& t = takes[i];
    const std::string where = "take " + std::to_string(i);
    if (!t.is_object()) throw InputError(path, where + " is not an object");
    for (auto it = t.begin(); it != t.end(); ++it)
      if (!kKnownTake.count(it.key())) throw InputError(path, where + " has unknown field '" + it.key() + "'");
    LibraryTake k;
    k.name = field<std::string>(t, "name", where, path);
    const std::string at = where + " (" + k.name + ")";
    k.group = field<std::string>(t, "group", at, path);
    k.source = field<std::string>(t, "source", at, path);
    k.file = field<std::string>(t, "file", at, path);
    k.speech = field<std::string>(t, "speech", at, path);
    k.speaker = field<std::string>(t, "speaker", at, path);
    k.style = field<std::string>(t, "style", at, path);
    k.licence = field<std::string>(t, "licence", at, path);
    k.parts = field<std::vector<std::string>>(t, "parts", at, path);
    k.source_fps = field<double>(t, "source_fps", at, path);
    k.frames = field<int>(t, "frames", at, path);
    k.offset = field<int64_t>(t, "offset", at, path);
    k.speech_offset = field<int64_t>(t, "speech_offset", at, path);
    if (k.name.empty() || k.speaker.empty() || k.licence.empty() || k.group.empty())
      throw InputError(path, at + " has an empty name, group, speaker or licence");
    if (!names.insert(k.name).second) throw InputError(path, "take '" + k.name + "' appears twice");
    for (const std::string& p : k.parts)
      if (!part_from_name(p)) throw InputError(path, at + " names an unknown part '" + p + "'");
    if (k.frames < 2 || k.frames > (1 << 26)) throw InputError(path, at + " has " + std::to_string(k.frames) + " frames");
    if (!(k.source_fps > 0 && k.source_fps <= 1000)) throw InputError(path, at + " has source_fps outside (0, 1000]");
    // Rows are packed take after take, in take order: anything else is a damaged or hand-made file.
    if (k.offset != lib->frames_)
      throw InputError(path, at + " starts at row " + std::to_string(k.offset) + ", expected " + std::to_string(lib->frames_));
    if (k.has_speech() != !k.speech.empty()) throw InputError(path, at + ": speech file and speech_offset disagree");
    if (k.speech_offset < -1) throw InputError(path, at + " has a negative speech_offset");
    if (k.has_speech() && k.speech_offset != lib->speech_frames_)
      throw InputError(path, at + " speech starts at row " + std::to_string(k.speech_offset) + ", expected " +
                                 std::to_string(lib->speech_frames_));
    lib->frames_ += k.frames;
    if (k.has_speech()) lib->speech_frames_ += k.frames;
    lib->takes_.push_back(std::move(k));
  }

  const SafetensorsFile& st = lib->file_;
  for (auto& [name, t] : st.tensors())
    if (!kLibraryTensors.count(name)) throw InputError(path, "unexpected tensor '" + name + "' (library layout mismatch)");
  const int64_t N = lib->frames_, S = lib->speech_frames_;
  constexpr int D = kMotionDescriptorDim;
  lib->motion_ = st.f32(kTensorMotion, {N, kRepDim});
  lib->speech_ = st.f32(kTensorSpeech, {S, kFeatureDim});
  const float* mindex = st.f32(kTensorMotionIndex, {N, D});
  const float* mscale = st.f32(kTensorMotionScale, {D});
  const float* sscale = st.f32(kTensorSpeechScale, {kFeatureDim});

  check_values(lib->motion_, N, kRepDim, kTensorMotion, path, motion_bounds());
  check_values(lib->speech_, S, kFeatureDim, kTensorSpeech, path, std::vector<float>(kFeatureDim, kMaxFeatureMagnitude));
  check_values(mindex, N, D, kTensorMotionIndex, path, std::vector<float>(D, kMaxScaledDescriptor));
  for (const float* s : {mscale, sscale}) {
    const int n = s == mscale ? D : kFeatureDim;
    for (int c = 0; c < n; ++c)
      if (!(std::isfinite(s[c]) && s[c] > 0))
        throw InputError(path, std::string("tensor '") + (s == mscale ? kTensorMotionScale : kTensorSpeechScale) +
                                   "' has a non-positive or non-finite entry at " + std::to_string(c));
  }

  auto ranges = [&](DescriptorIndex& ix, bool speech) {
    for (int i = 0; i < static_cast<int>(lib->takes_.size()); ++i) {
      const LibraryTake& k = lib->takes_[i];
      if (!speech) ix.ranges.push_back({i, k.offset, k.frames});
      else if (k.has_speech()) ix.ranges.push_back({i, k.speech_offset, k.frames});
    }
  };
  auto norms = [](DescriptorIndex& ix, int64_t rows) {
    ix.norms.resize(rows);
    for (int64_t r = 0; r < rows; ++r) {
      double s = 0;
      for (int c = 0; c < ix.dim; ++c) s += double(ix.scaled[r * ix.dim + c]) * ix.scaled[r * ix.dim + c];
      ix.norms[r] = static_cast<float>(s);
    }
  };
  DescriptorIndex& mi = lib->motion_index_;
  mi.dim = D;
  mi.scaled = mindex;
  mi.scale.assign(mscale, mscale + D);
  mi.first_usable = 1;
  ranges(mi, false);
  norms(mi, N);
  // The stored index must be the motion's: recompute a few frames of every take (the first
  // usable, the middle, the last) and refuse a file whose index was built from other motion.
  for (const LibraryTake& k : lib->takes_) {
    for (int t : {1, k.frames / 2, k.frames - 1}) {
      // Frame t's velocity reaches back one frame: two rows give its descriptor.
      const std::vector<float> desc = motion_descriptors(lib->motion_ + (k.offset + t - 1) * kRepDim, 2, kFeatureFps);
      for (int c = 0; c < D; ++c) {
        const float want = desc[D + c] / mscale[c];
        const float got = mindex[(k.offset + t) * D + c];
        if (std::fabs(want - got) > 1e-3f * (1.0f + std::fabs(want)))
          throw InputError(path, "tensor '" + std::string(kTensorMotionIndex) + "' does not match the motion of take '" +
                                     k.name + "' at frame " + std::to_string(t) + " (damaged, or built by another motus)");
      }
    }
  }
  DescriptorIndex& si = lib->speech_index_;
  si.dim = kFeatureDim;
  si.scale.assign(sscale, sscale + kFeatureDim);
  si.owned.resize(static_cast<size_t>(S) * kFeatureDim);
  for (int64_t r = 0; r < S; ++r)
    for (int c = 0; c < kFeatureDim; ++c) si.owned[r * kFeatureDim + c] = lib->speech_[r * kFeatureDim + c] / sscale[c];
  si.scaled = si.owned.data();
  si.first_usable = 0;
  ranges(si, true);
  norms(si, S);
  return lib;
}

std::vector<std::string> Library::speakers() const {
  std::set<std::string> s;
  for (const auto& t : takes_) s.insert(t.speaker);
  return {s.begin(), s.end()};
}

std::vector<int> Library::takes_named(const std::string& name) const {
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(takes_.size()); ++i)
    if (takes_[i].name == name || takes_[i].group == name) out.push_back(i);
  return out;
}

// Three windows of the speech (a quarter, half and three quarters in) are searched in the
// speaker's takes; the same take's best window must match all three at under 1 % of the features'
// scaled variance per sampled frame and column (unrelated speech lies near 200 %: two independent
// unit-variance values), and at under 1 % of the next-best distinct place's distance: silence, or
// any stretch that many places match about equally, identifies no recording.
int Library::take_with_speech(const float* features, int frames, const std::string& speaker) const {
  constexpr int w = 32;
  if (speaker.empty() || frames < 2 * w || speech_index_.ranges.empty()) return -1;
  const double limit = 0.01 * static_cast<double>(sampled_offsets(w, speech_index_.first_usable).size()) * kFeatureDim;
  int take = -1;
  for (int probe = 1; probe <= 3; ++probe) {
    WindowQuery q;
    q.on = MatchOn::Speech;
    q.descriptors = features + static_cast<size_t>(probe * (frames - w) / 4) * kFeatureDim;
    q.frames = w;
    q.k = 2;
    q.min_gap = w;
    q.speaker = speaker;
    std::vector<WindowMatch> m;
    try {
      m = search(q);
    } catch (const InputError&) {  // no speech of that speaker: nothing to match
      return -1;
    }
    if (m.empty() || m[0].distance > limit || (take >= 0 && m[0].take != take)) return -1;
    if (m.size() > 1 && !(m[0].distance < 0.01 * m[1].distance)) return -1;
    take = m[0].take;
  }
  return take;
}

std::span<const float> Library::motion(int take) const {
  const LibraryTake& t = takes_.at(take);
  return {motion_ + t.offset * kRepDim, static_cast<size_t>(t.frames) * kRepDim};
}

std::span<const float> Library::speech(int take) const {
  const LibraryTake& t = takes_.at(take);
  if (!t.has_speech()) return {};
  return {speech_ + t.speech_offset * kFeatureDim, static_cast<size_t>(t.frames) * kFeatureDim};
}

std::vector<WindowMatch> Library::search(const WindowQuery& q) const {
  const DescriptorIndex& ix = index(q.on);
  if (!q.speaker.empty()) {
    const auto sp = speakers();
    if (!std::binary_search(sp.begin(), sp.end(), q.speaker))
      throw InputError(path(), "no take of speaker '" + q.speaker + "' in this library");
  }
  std::vector<char> allowed(ix.ranges.size());
  for (size_t r = 0; r < ix.ranges.size(); ++r) {
    const int take = ix.ranges[r].take;
    allowed[r] = (q.speaker.empty() || takes_[take].speaker == q.speaker) &&
                 std::find(q.exclude.begin(), q.exclude.end(), take) == q.exclude.end();
  }
  return search_windows(ix, q, allowed);
}

}  // namespace motus
