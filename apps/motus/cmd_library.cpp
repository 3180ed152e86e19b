// `motus library build --data DIR --out F [--exclude TAKE ...] [--include-licence TAG ...]` and
// `motus library info F [--json]`: the conversational motion library (runtime/retrieval/library.h,
// docs/library.md). --exclude is how a cross-validation fold leaves its held-out take (and the
// take's mirror) out of the library it retrieves from.
#include "checks.h"
#include "cli.h"
#include "runtime/error.h"
#include "runtime/retrieval/library.h"
#include "runtime/retrieval/library_build.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

namespace {

struct BuildParams {
  std::string data, out;
  std::vector<std::string> exclude, licences;
  bool quiet = false;
};

int build(const BuildParams& p) {
  if (std::filesystem::path(p.out).extension() != ".safetensors")
    throw motus::InputError(p.out, "--out must be a .safetensors file");
  motus::cli::check_output_file(p.out, "--out");
  motus::LibraryBuildOptions o;
  o.data = p.data;
  o.exclude = p.exclude;
  o.licences = p.licences;
  if (!p.quiet) o.log = [](const std::string& s) { std::printf("  %s\n", s.c_str()); };
  const motus::LibraryBuildSummary s = motus::build_library(o, p.out);
  std::printf("%s: %d takes (%d with speech), %lld frames (%.1f min at 30 fps)%s\n", p.out.c_str(), s.takes,
              s.speech_takes, s.frames, s.frames / 1800.0,
              s.skipped.empty() ? "" : (", " + std::to_string(s.skipped.size()) + " unreadable skipped").c_str());
  return motus::cli::kOk;
}

int info(const std::string& path, bool json) {
  motus::cli::check_input_file(path, "library");
  const auto lib = motus::Library::load(path);
  if (json) {
    nlohmann::json takes = nlohmann::json::array();
    for (const auto& t : lib->takes())
      takes.push_back({{"name", t.name}, {"group", t.group}, {"source", t.source}, {"file", t.file},
                       {"speech", t.speech}, {"speaker", t.speaker}, {"style", t.style}, {"licence", t.licence},
                       {"frames", t.frames}, {"source_fps", t.source_fps}});
    const nlohmann::json j = {{"path", path}, {"format_version", motus::kLibraryFormatVersion},
                              {"built_by", lib->built_by()}, {"excluded", lib->excluded()},
                              {"frames", lib->frames()}, {"speech_frames", lib->speech_frames()},
                              {"speakers", lib->speakers()}, {"takes", takes}};
    std::printf("%s\n", j.dump(1).c_str());
    return motus::cli::kOk;
  }
  std::printf("%s: motus library v%d (%s), %zu takes, %lld frames (%.1f min), %lld with speech\n", path.c_str(),
              motus::kLibraryFormatVersion, lib->built_by().c_str(), lib->takes().size(),
              static_cast<long long>(lib->frames()), lib->frames() / 1800.0, static_cast<long long>(lib->speech_frames()));
  if (!lib->excluded().empty()) {
    std::printf("  excluded at build:");
    for (const auto& x : lib->excluded()) std::printf(" %s", x.c_str());
    std::printf("\n");
  }
  std::printf("  %-28s %-14s %-7s %-16s %7s %6s  %s\n", "take", "speaker", "source", "licence", "frames", "src fps",
              "speech");
  std::map<std::string, long long> per_speaker;
  for (const auto& t : lib->takes()) {
    std::printf("  %-28s %-14s %-7s %-16s %7d %6g  %s\n", t.name.c_str(), t.speaker.c_str(), t.source.c_str(),
                t.licence.c_str(), t.frames, t.source_fps, t.has_speech() ? "yes" : "no");
    per_speaker[t.speaker] += t.frames;
  }
  for (const auto& [s, n] : per_speaker) std::printf("  speaker %s: %.1f min\n", s.c_str(), n / 1800.0);
  return motus::cli::kOk;
}

motus::cli::Command library_cmd("library", [](CLI::App& app) {
  app.description("Build or inspect the conversational motion library (real capture the engine retrieves from)");
  app.require_subcommand(1);
  auto bp = std::make_shared<BuildParams>();
  CLI::App* b = app.add_subcommand("build", "Build a library from every conversational take under a data folder");
  b->add_option("--data", bp->data, "Data folder (../shared/data, or a BEAT/BEAT2/ZEGGS release)")->required();
  b->add_option("--out", bp->out, "Output library (.safetensors)")->required();
  b->add_option("--exclude", bp->exclude, "Leave out this take (name, or the group of a take and its mirror); repeatable");
  b->add_option("--include-licence", bp->licences,
                "Keep only takes under this licence tag (CC-BY-NC-4.0, CC-BY-NC-ND-4.0); repeatable; default: all")
      ->check(CLI::IsMember({"CC-BY-NC-4.0", "CC-BY-NC-ND-4.0"}));
  b->add_flag("--quiet", bp->quiet, "Only the summary line");
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* i = app.add_subcommand("info", "Check a library file and list its takes");
  i->add_option("library", *path, "Library file")->required();
  i->add_flag("--json", *json, "Machine-readable listing on stdout");
  return [bp, b, i, path, json]() {
    if (b->parsed()) return build(*bp);
    if (i->parsed()) return info(*path, *json);
    return static_cast<int>(motus::cli::kUsage);
  };
});

}  // namespace
