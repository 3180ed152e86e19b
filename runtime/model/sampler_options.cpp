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

Retrieval parse_retrieval(const std::string& s, const std::string& what) {
  if (s == "off") return Retrieval::Off;
  if (s == "inpaint") return Retrieval::Inpaint;
  if (s == "guide") return Retrieval::Guide;
  if (s == "init") return Retrieval::Init;
  throw InputError(what, "unknown retrieval '" + s + "' (off|inpaint|guide|init)");
}

const char* retrieval_name(Retrieval r) {
  switch (r) {
    case Retrieval::Inpaint: return "inpaint";
    case Retrieval::Guide: return "guide";
    case Retrieval::Init: return "init";
    default: return "off";
  }
}

const char* sampler_name(Sampler s) { return s == Sampler::Ddpm ? "ddpm" : "ddim"; }

const char* uncond_name(Uncond u) { return u == Uncond::Style ? "style" : u == Uncond::Speech ? "speech" : ""; }

}  // namespace motus
