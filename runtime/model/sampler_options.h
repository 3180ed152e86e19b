// The sampler's choices as types, parsed once where text comes in (the CLI, the C API, Python,
// the model file) and compared as enums everywhere else.
#pragma once
#include <string>

namespace motus {

enum class Sampler { Ddim, Ddpm };  // respaced deterministic DDIM (eta = 0), or the full DDPM chain
// Guidance's unconditional pass: drop the style only (MMoFusion) or the speech as well (the
// audio tokens become the learnt empty-speech vector). Model = the model file's choice.
enum class Uncond { Model, Style, Speech };

// Throw InputError naming `what` and the accepted words.
Sampler parse_sampler(const std::string& s, const std::string& what = "sampler");
Uncond parse_uncond(const std::string& s, const std::string& what = "uncond");  // "" = Model
const char* sampler_name(Sampler s);
const char* uncond_name(Uncond u);  // "" for Model

}  // namespace motus
