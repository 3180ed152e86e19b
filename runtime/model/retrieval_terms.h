// The arithmetic of retrieval-augmented sampling (#32), in the model's normalised space, applied
// by the Generator's loop at the seam sampler.h marks. `ref` is the retrieved exemplar and
// `mask` 1 where it applies (a window with an exemplar, a part its capture has, a frame not
// otherwise known). Own code; the ideas are from:
//  - inpaint: ExGes (arXiv 2503.06499), retrieved poses as partial masks, done as the known-frame
//    clamp is, but soft: x_t moves a fraction w of the way to the exemplar noised to t;
//  - guide: RAG-Gesture (Mughal et al., arXiv 2412.06786), retrieval guidance on the estimate:
//    x0 moves toward the exemplar by a weight that fades over the steps;
//  - init: RAG-Gesture starts from the DDIM-inverted exemplar; here, more cheaply, the chain
//    starts part-way (SDEdit-like) from the exemplar noised to that step, skipping the others.
#pragma once

namespace motus {

// x = (1 - w) x + w (sqrt(ab) ref + sqrt(1 - ab) eps) where mask = 1.
void retrieval_inpaint(float* x, const float* ref, const float* mask, const float* eps, long n, double ab, float w);
// Init's start for one window: x = sqrt(ab) ref + sqrt(1 - ab) x (x holds the initial noise).
// Everywhere, not under the mask: a column without capture (ref 0, the mean pose) must carry
// the noise level of the new first step, not the pure noise of the skipped ones.
void retrieval_init(float* x, const float* ref, long n, double ab);
// x0 = x0 + w (ref - x0) where mask = 1.
void retrieval_guide(float* x0, const float* ref, const float* mask, long n, float w);
// Guide's weight at step k of `count`: strength, fading linearly to strength / count at the last.
float retrieval_guide_weight(float strength, int k, int count);
// Init's first step: strength 1 starts at the last step (the exemplar barely noised), small
// strengths near the first.
int retrieval_init_step(float strength, int count);

}  // namespace motus
