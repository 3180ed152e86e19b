"""The sampler's limits and fallbacks on the PyTorch side: the numbers of the runtime's
runtime/model/sampler_limits.h (tests/python/test_model_contract.py checks that the two agree).
The config's defaults, its validation and the sampler's default steps read them from here."""
MIN_STEPS = 1
MAX_STEPS = 1000          # the diffusion chain MMoFusion trains with
MAX_GUIDANCE = 20.0       # classifier-free guidance weight, 0..20

# A model file from before it carried its own sampler defaults: DDIM 25 steps offline, 6 live,
# MMoFusion's ω 3.
FALLBACK_OFFLINE_STEPS = 25
FALLBACK_LIVE_STEPS = 6
FALLBACK_GUIDANCE = 3.0

# Retrieval-augmented sampling (#32): strength 0..1; a model file without its own default gets
# retrieval off, and 0.5 when a caller turns it on without a strength.
MAX_RETRIEVAL_STRENGTH = 1.0
FALLBACK_RETRIEVAL_STRENGTH = 0.5
