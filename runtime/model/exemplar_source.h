// Where retrieval-augmented sampling (#32) gets its capture. The Generator asks once per window,
// before the reverse chain; the implementation (runtime/retrieval/exemplar_retriever.h) searches
// the motion library. An interface here so the model library need not link the retrieval one.
#pragma once
#include <cstdint>
#include <vector>

namespace motus {

struct WindowRequest;

// Where the previous window of a stream took its exemplar, so the next can continue the same
// capture (motion matching: keep following the clip while it still fits) instead of jumping to
// another place every window. Owned by the stream (live: its ModelWorker job), written by the
// source on the stream's model thread only.
struct ExemplarCursor {
  int take = -1;               // -1: none yet
  int64_t library_frame = 0;   // first frame of that exemplar in its take
  int64_t stream_frame = 0;    // first frame of the window it was taken for
  int64_t picked_at = 0;       // stream frame of the window that picked that piece of capture
  // The gap between the stream's motion and the capture where it was picked (rep_dim values),
  // faded over stream time so the stream blends into the capture rather than jumping to it.
  std::vector<float> offset;
  int64_t offset_frame = 0;    // stream frame the offset was measured at
};

class ExemplarSource {
 public:
  virtual ~ExemplarSource() = default;
  // Fill `rows` (r.frames x rep_dim, de-normalised, the model's representation) with the capture
  // nearest to this window, of the window's identity only, and `parts` (n_parts flags, the
  // model's part order) with 1 for the body parts that capture has. false: nothing fits (no
  // take of this speaker long enough); the window is sampled without retrieval.
  virtual bool retrieve(const WindowRequest& r, float* rows, uint8_t* parts) const = 0;
};

}  // namespace motus
