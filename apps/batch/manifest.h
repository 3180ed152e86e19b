// A batch manifest: the clips to render, one item each, as CSV (a header row naming the columns)
// or JSON Lines (one object per line). Columns / keys:
//   audio (required)  speech file; a relative path is taken from the manifest's own folder
//   id                output name stem (default: the audio file's stem); unique in the manifest
//   emotion, identity names or indices in the model's tables
//   seed, steps, guidance, smooth   the sampler settings of `motus render`
//   outputs           any of bvh, npz, mp4 (CSV: separated by ';' or spaces; JSON: a list or a string)
//   avatar            .vrm / .glb for the mp4 (default: the built-in avatar)
// A column or key outside this list makes the whole manifest bad (a typo must not be ignored);
// a bad value makes only its item bad, and the batch goes on without it.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "apps/batch/render_job.h"

namespace motus::batch {

struct BatchItem {
  int line = 0;           // 1-based line in the manifest (0: given from code)
  std::string id;         // output stem
  std::string audio;      // resolved path
  std::optional<std::string> emotion, identity;
  std::optional<uint64_t> seed;
  std::optional<int> steps;
  std::optional<float> guidance;
  std::optional<double> smooth;
  std::vector<std::string> outputs;  // empty: the batch's default outputs
  std::string avatar;
  std::string error;      // non-empty: the item is bad (why, one line); nothing is rendered
};

// Reads a manifest (.csv, .jsonl / .ndjson; other names: JSON Lines if the first non-blank
// character is '{', else CSV). Throws InputError naming the file for an unreadable file, an
// unknown column, a missing `audio` column or an empty manifest. Duplicate ids are item errors.
std::vector<BatchItem> read_manifest(const std::string& path);

// One item from a JSON object's text (what a JSONL line holds; the Python API passes dicts this
// way). Relative audio paths are taken from `base_dir`. Never throws: problems go to item.error.
BatchItem item_from_json(const std::string& json_text, const std::string& base_dir, int line = 0);

// Marks every item after the first with the same id as bad.
void mark_duplicate_ids(std::vector<BatchItem>& items);

// "bvh", "npz", "mp4" from "bvh;mp4", "bvh mp4" or "bvh,mp4"; throws InputError for others.
std::vector<std::string> parse_outputs(const std::string& text, const std::string& what);

}  // namespace motus::batch
