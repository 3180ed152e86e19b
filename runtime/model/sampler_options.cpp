#include "runtime/model/sampler_options.h"

#include "runtime/error.h"

namespace motus {

Sampler parse_sampler(const std::string& s, const std::string& what) {
  if (s == "ddim") return Sampler::Ddim;
  if (s == "ddpm") return Sampler::Ddpm;
  throw ArgumentError(what, ": unknown sampler '" + s + "' (ddim|ddpm)");
}

Uncond parse_uncond(const std::string& s, const std::string& what) {
  if (s.empty()) return Uncond::Model;
  if (s == "style") return Uncond::Style;
  if (s == "speech") return Uncond::Speech;
  throw ArgumentError(what, ": unknown uncond '" + s + "' (style|speech)");
}

const char* sampler_name(Sampler s) { return s == Sampler::Ddpm ? "ddpm" : "ddim"; }

const char* uncond_name(Uncond u) { return u == Uncond::Style ? "style" : u == Uncond::Speech ? "speech" : ""; }

}  // namespace motus
