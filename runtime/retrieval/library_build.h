// `motus library build`: every conversational take found under a data folder (../shared/data, or
// a BEAT/BEAT2/ZEGGS release in its published layout), read with the `motus convert` importers,
// resampled to kFeatureFps, encoded, with speech features where a .wav belongs to the take, into
// one library file (library.h, docs/library.md). Which files are conversational and how takes are
// named follows training/motus_train/layouts.py: BEAT/BEAT2 `<id>_<speaker>_<a>_<b>_<c>`, ZEGGS
// `NNN_<Style>_<take>_[mirror_]x_<a>_<b>`; motion-only releases (Bandai, CMU) are not conversational.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace motus {

struct LibraryBuildOptions {
  std::string data;                       // folder searched recursively
  std::vector<std::string> exclude;       // take names or groups (a take and its mirror) left out
  std::vector<std::string> licences;      // SPDX tags kept (library_format.h); empty: every licence
  std::function<void(const std::string&)> log;  // one line per take read or skipped; may be empty
};

struct LibraryBuildSummary {
  int takes = 0;
  int speech_takes = 0;
  long long frames = 0;
  std::vector<std::string> skipped;  // "file: why", takes that could not be read
};

// A conversational take found under the data folder, before it is read.
struct TakeFile {
  std::string name, group, source, speaker, style, licence;
  std::string motion, speech;  // absolute paths; speech empty when none
  std::string motion_rel, speech_rel;  // relative to the data folder
};
// Sorted by name; a take present as both .bvh and .npy (a ZEGGS release) is read from the BVH.
std::vector<TakeFile> find_conversational_takes(const std::string& data);

// Writes the library to `out`. InputError for a missing folder, an --exclude or --include-licence
// that matches nothing, or no take left; RuntimeError when `out` cannot be written.
LibraryBuildSummary build_library(const LibraryBuildOptions& opt, const std::string& out);

}  // namespace motus
