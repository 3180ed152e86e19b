// Rendering the items of a manifest: one model shared by every worker thread (its packed weights
// are read-only), each worker rendering one item at a time. Every item ends in one of three ways
// and the batch always goes on: rendered (its outputs committed atomically), skipped (every
// output it asks for is already there: a re-run does nothing), or failed (a one-line reason in
// DIR/failures.jsonl). DIR/.motus-batch/journal.jsonl gets one line per item outcome, so what each
// worker wrote is on record.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "apps/batch/manifest.h"
#include "apps/batch/motion_files.h"
#include "apps/batch/render_job.h"

namespace motus {
class Model;
}

namespace motus::batch {

struct BatchOptions {
  std::string out_dir;
  std::vector<std::string> outputs = {"bvh"};  // for items that name none
  RenderSettings defaults;                     // for what items leave unset (threads: per worker)
  int width = 1280, height = 720;              // mp4 frame size
  std::string avatar;                          // mp4 avatar for items that name none
  std::string worker = "";                     // who ran it, for the journal ("host:pid" when empty)
};

struct ItemResult {
  enum Status { kRendered, kSkipped, kFailed } status = kFailed;
  std::string id, audio, error;
  int line = 0;
  std::vector<std::string> written;  // committed output paths
  double audio_seconds = 0, seconds = 0;
};

// The output paths of an item: DIR/ID.bvh, DIR/ID.npz, DIR/ID.mp4.
std::vector<std::string> item_outputs(const BatchItem& item, const BatchOptions& o);

// Renders one item (or skips it, or says why it cannot). Never throws.
ItemResult run_item(const std::shared_ptr<const Model>& model, const BatchItem& item, const BatchOptions& o);

// Appends the item's outcome to DIR/.motus-batch/journal.jsonl (one write, O_APPEND).
void journal(const ItemResult& r, const BatchOptions& o);

struct BatchSummary {
  int rendered = 0, skipped = 0, failed = 0;
  double seconds = 0, audio_seconds = 0;
  std::vector<ItemResult> results;  // in manifest order
};

// `workers` threads (0 = one per core), `threads` model threads each. `progress` hears every
// finished item (from worker threads, one at a time). Writes DIR/failures.jsonl (removed when
// nothing failed).
BatchSummary run_batch(const std::shared_ptr<const Model>& model, const std::vector<BatchItem>& items,
                       const BatchOptions& o, int workers, const std::function<void(const ItemResult&, int done)>& progress = {});

// Writes the failures file for these results (atomic; removed when none failed).
void write_failures(const std::vector<ItemResult>& results, const std::string& out_dir);

}  // namespace motus::batch
