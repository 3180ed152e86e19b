// The sampler's choices as types, parsed once where text comes in (the CLI, the C API, Python,
// the model file) and compared as enums everywhere else.
#pragma once
#include <string>

namespace motus {

enum class Sampler { Ddim, Ddpm };  // respaced deterministic DDIM (eta = 0), or the full DDPM chain
// Guidance's unconditional pass: drop the style only (MMoFusion) or the speech as well (the
// audio tokens become the learnt empty-speech vector). Model = the model file's choice.
enum class Uncond { Model, Style, Speech };
// Retrieval-augmented sampling (#32; runtime/model/retrieval_terms.h): retrieved capture enters
// the reverse chain as a soft clamp on x_t (Inpaint), a fading pull on x0 (Guide), or the start
// of a shortened chain from the noised exemplar (Init). Off leaves the loop untouched.
enum class Retrieval { Off, Inpaint, Guide, Init };

// Throw InputError naming `what` and the accepted words.
Sampler parse_sampler(const std::string& s, const std::string& what = "sampler");
Uncond parse_uncond(const std::string& s, const std::string& what = "uncond");  // "" = Model
Retrieval parse_retrieval(const std::string& s, const std::string& what = "retrieval");
const char* sampler_name(Sampler s);
const char* retrieval_name(Retrieval r);
const char* uncond_name(Uncond u);  // "" for Model

}  // namespace motus
