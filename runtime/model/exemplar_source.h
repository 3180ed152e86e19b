// Where retrieval-augmented sampling (#32) gets its capture. The Generator asks once per window,
// before the reverse chain; the implementation (runtime/retrieval/exemplar_retriever.h) searches
// the motion library. An interface here so the model library need not link the retrieval one.
#pragma once
#include <cstdint>

namespace motus {

struct WindowRequest;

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
