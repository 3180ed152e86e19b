#include "runtime/retrieval/library_build.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "runtime/contract.h"
#include "runtime/error.h"
#include "runtime/io/audio_io.h"
#include "runtime/model/safetensors.h"
#include "runtime/motion/capture_import.h"
#include "runtime/motion/clip_resample.h"
#include "runtime/motion/representation.h"
#include "runtime/motion/skeleton.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/library_format.h"
#include "runtime/retrieval/motion_descriptor.h"
#include "runtime/stream/audio_source.h"
#include "runtime/stream/features.h"

namespace fs = std::filesystem;

namespace motus {

namespace {

const std::regex kBeatName(R"(^(\d+)_([a-z]+)_\d+_\d+_\d+$)");
const std::regex kZeggsName(R"(^(\d{3})_([A-Za-z]+)_(\d+)_(mirror_)?x_(\d+)_(\d+)$)");

const SourceLicence& licence_of(const std::string& source) {
  for (const auto& l : kSourceLicences)
    if (source == l.source) return l;
  throw RuntimeError("library: no licence known for source '" + source + "'");
}

// The take's wav: beside it, or in the release's sibling wave16k/ folder (BEAT2).
std::string speech_beside(const fs::path& motion) {
  for (const fs::path& c : {fs::path(motion).replace_extension(".wav"),
                            motion.parent_path().parent_path() / "wave16k" / (motion.stem().string() + ".wav")})
    if (fs::is_regular_file(c)) return c.string();
  return "";
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

struct Scale {
  std::vector<float> motion, speech;
};

// Positions and velocities are each one group, scaled by the group's standard deviation over the
// library (every coordinate of a group in the same unit keeps the geometry: a per-column scale
// would blow up the spine's tiny motion). Speech features differ per column (mel, MFCC, pitch,
// voicing): one scale per column, as the model's own feature normalisation.
Scale fit_scales(const std::vector<float>& desc, const std::vector<float>& speech) {
  constexpr int D = kMotionDescriptorDim, P = D / 2;
  Scale s;
  s.motion.assign(D, 1.0f);
  const int64_t N = static_cast<int64_t>(desc.size() / D);
  for (int g = 0; g < 2; ++g) {
    double var = 0;
    for (int c = g * P; c < (g + 1) * P; ++c) {
      double m = 0, m2 = 0;
      for (int64_t r = 0; r < N; ++r) m += desc[r * D + c];
      m /= std::max<int64_t>(N, 1);
      for (int64_t r = 0; r < N; ++r) m2 += (desc[r * D + c] - m) * (desc[r * D + c] - m);
      var += m2 / std::max<int64_t>(N, 1);
    }
    const float sd = static_cast<float>(std::sqrt(var / P));
    for (int c = g * P; c < (g + 1) * P; ++c) s.motion[c] = sd > 1e-6f ? sd : 1.0f;
  }
  s.speech.assign(kFeatureDim, 1.0f);
  const int64_t S = static_cast<int64_t>(speech.size() / kFeatureDim);
  for (int c = 0; c < kFeatureDim && S > 1; ++c) {
    double m = 0, m2 = 0;
    for (int64_t r = 0; r < S; ++r) m += speech[r * kFeatureDim + c];
    m /= S;
    for (int64_t r = 0; r < S; ++r) m2 += (speech[r * kFeatureDim + c] - m) * (speech[r * kFeatureDim + c] - m);
    const float sd = static_cast<float>(std::sqrt(m2 / S));
    s.speech[c] = sd > 1e-6f ? sd : 1.0f;
  }
  return s;
}

}  // namespace

std::vector<TakeFile> find_conversational_takes(const std::string& data) {
  const fs::path root(data);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw InputError(data, "no such folder");
  std::map<std::string, TakeFile> by_name;
  std::map<std::string, int> rank;  // .bvh over .npz over .npy for one take name
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::skip_permission_denied, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    if (it->is_regular_file(ec)) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& p : files) {
    const std::string ext = lower(p.extension().string()), stem = p.stem().string();
    std::smatch m;
    TakeFile t;
    t.name = t.group = stem;
    int r = 0;
    if ((ext == ".npz" || ext == ".bvh") && std::regex_match(stem, m, kBeatName)) {
      t.source = ext == ".npz" ? "beat2" : "beat";
      t.speaker = t.source + "_" + m[2].str();
      t.style = "neutral";  // BEAT's emotion annotations are not read (as layouts.py)
      r = ext == ".bvh" ? 3 : 2;
    } else if ((ext == ".npy" || ext == ".bvh") && std::regex_match(stem, m, kZeggsName)) {
      t.source = "zeggs";
      t.speaker = "zeggs_actress";
      t.style = lower(m[2].str());
      t.group = std::regex_replace(stem, std::regex("_mirror_x_"), "_x_");
      r = ext == ".bvh" ? 3 : 1;
    } else {
      continue;  // not conversational capture (Bandai, CMU, other BVH), or not motion
    }
    t.licence = licence_of(t.source).licence;
    t.motion = p.string();
    t.speech = speech_beside(p);
    t.motion_rel = p.lexically_relative(root).generic_string();
    if (!t.speech.empty()) t.speech_rel = fs::path(t.speech).lexically_relative(root).generic_string();
    if (rank[stem] < r) {
      rank[stem] = r;
      by_name[stem] = t;
    }
  }
  std::vector<TakeFile> out;
  for (auto& [name, t] : by_name) out.push_back(std::move(t));
  return out;
}

LibraryBuildSummary build_library(const LibraryBuildOptions& opt, const std::string& out) {
  auto log = [&](const std::string& s) {
    if (opt.log) opt.log(s);
  };
  std::vector<TakeFile> found = find_conversational_takes(opt.data);
  for (const std::string& x : opt.exclude)
    if (std::none_of(found.begin(), found.end(), [&](const TakeFile& t) { return t.name == x || t.group == x; }))
      throw ArgumentError("exclude", " " + x + ": no conversational take of that name (or group) under " + opt.data);
  for (const std::string& l : opt.licences)
    if (std::none_of(std::begin(kSourceLicences), std::end(kSourceLicences),
                     [&](const SourceLicence& s) { return l == s.licence; }))
      throw ArgumentError("include_licence", " " + l + ": unknown licence tag (known: CC-BY-NC-4.0, CC-BY-NC-ND-4.0)");
  std::vector<TakeFile> takes;
  for (TakeFile& t : found) {
    const bool excluded = std::find_if(opt.exclude.begin(), opt.exclude.end(), [&](const std::string& x) {
                            return t.name == x || t.group == x;
                          }) != opt.exclude.end();
    const bool licensed =
        opt.licences.empty() || std::find(opt.licences.begin(), opt.licences.end(), t.licence) != opt.licences.end();
    if (excluded) log("exclude " + t.name);
    else if (licensed) takes.push_back(std::move(t));
  }
  if (takes.empty()) throw InputError(opt.data, "no conversational take left to build a library from");

  LibraryBuildSummary sum;
  std::vector<float> motion, speech, desc;
  nlohmann::json jtakes = nlohmann::json::array();
  std::set<std::string> sources;
  for (const TakeFile& t : takes) {
    MotionClip clip;
    try {
      clip = read_motion_file(t.motion);
    } catch (const InputError& e) {  // one unreadable file must not stop the build; it is named
      sum.skipped.push_back(e.what());
      log(std::string("skip ") + e.what());
      continue;
    }
    const double source_fps = clip.fps;
    clip = resample_clip(clip, kFeatureFps);
    std::vector<float> rep = encode(clip);
    int frames = clip.frames();
    std::vector<float> feats;
    if (!t.speech.empty()) {
      const std::vector<float> pcm = load_audio_16k(t.speech);
      feats = extract_features(pcm.data(), pcm.size());
      // Motion and speech cover the same time from frame 0; the longer is cut (as the training corpus).
      frames = std::min<int>(frames, static_cast<int>(feats.size() / kFeatureDim));
      feats.resize(static_cast<size_t>(frames) * kFeatureDim);
      rep.resize(static_cast<size_t>(frames) * kRepDim);
    }
    if (frames < 2) {
      sum.skipped.push_back(t.motion + ": under 2 frames");
      continue;
    }
    const std::vector<float> d = motion_descriptors(rep.data(), frames, kFeatureFps);
    nlohmann::json parts = nlohmann::json::array();
    for (int p = 0; p < kPartCount; ++p)
      if (clip.parts[p]) parts.push_back(std::string(part_name(static_cast<Part>(p))));
    const int64_t offset = static_cast<int64_t>(motion.size() / kRepDim);
    const int64_t speech_offset = feats.empty() ? -1 : static_cast<int64_t>(speech.size() / kFeatureDim);
    jtakes.push_back({{"name", t.name}, {"group", t.group}, {"source", t.source}, {"file", t.motion_rel},
                      {"speech", t.speech.empty() ? "" : t.speech_rel}, {"speaker", t.speaker}, {"style", t.style},
                      {"licence", t.licence}, {"parts", parts}, {"source_fps", source_fps}, {"frames", frames},
                      {"offset", offset}, {"speech_offset", speech_offset}});
    motion.insert(motion.end(), rep.begin(), rep.end());
    speech.insert(speech.end(), feats.begin(), feats.end());
    desc.insert(desc.end(), d.begin(), d.end());
    sources.insert(t.source);
    ++sum.takes;
    sum.speech_takes += feats.empty() ? 0 : 1;
    sum.frames += frames;
    log(t.name + ": " + std::to_string(frames) + " frames (" + t.speaker + ", " + t.licence +
        (feats.empty() ? ", motion only)" : ", with speech)"));
  }
  if (sum.takes == 0) throw InputError(opt.data, "none of the conversational takes could be read");

  const Scale sc = fit_scales(desc, speech);
  constexpr int D = kMotionDescriptorDim;
  for (size_t i = 0; i < desc.size(); ++i) desc[i] /= sc.motion[i % D];
  nlohmann::json attribution = nlohmann::json::object();
  for (const std::string& s : sources) attribution[s] = licence_of(s).attribution;
  std::vector<std::string> excluded = opt.exclude;
  std::sort(excluded.begin(), excluded.end());
  const nlohmann::json header = {{"fps", kFeatureFps},
                                 {"rep_dim", kRepDim},
                                 {"representation_version", std::to_string(kRepresentationVersion)},
                                 {"skeleton_version", std::to_string(canonical_skeleton().version)},
                                 {"features_version", std::to_string(kFeaturesVersion)},
                                 {"feature_dim", kFeatureDim},
                                 {"descriptor", {{"bones", kEvalBones}, {"sample_stride", kSampleStride}}},
                                 {"takes", jtakes},
                                 {"attribution", attribution},
                                 {"built_by", std::string("motus ") + MOTUS_VERSION},
                                 {"excluded", excluded}};
  const int64_t N = sum.frames, S = static_cast<int64_t>(speech.size() / kFeatureDim);
  write_safetensors(out, {{kLibraryVersionKey, std::to_string(kLibraryFormatVersion)}, {kLibraryHeaderKey, header.dump()}},
                    {{kTensorMotion, DType::F32, {N, kRepDim}, motion.data()},
                     {kTensorSpeech, DType::F32, {S, kFeatureDim}, speech.data()},
                     {kTensorMotionIndex, DType::F32, {N, D}, desc.data()},
                     {kTensorMotionScale, DType::F32, {D}, sc.motion.data()},
                     {kTensorSpeechScale, DType::F32, {kFeatureDim}, sc.speech.data()}});
  Library::load(out);  // what was written reads back under every check, or the build fails here
  return sum;
}

}  // namespace motus
