// Where the CLI finds the shipped model when --model is not given, so `motus` works from any
// folder: $MOTUS_MODEL, then next to the executable (the build tree's assets/, an installed
// prefix's share/motus/), then ./assets/ as a last resort.
#pragma once
#include <string>

namespace motus::cli {

// The path to use for --model: `given` when not empty, else the first default that exists.
// Throws InputError listing the places looked in when none does.
std::string resolve_model_path(const std::string& given);
// The same for --library: $MOTUS_LIBRARY, then the shipped library (assets/library/beat2.safetensors,
// share/motus/library/ when installed).
// required false (retrieval only by the model's default): "" when no library is found.
std::string resolve_library_path(const std::string& given, bool required = true);

}  // namespace motus::cli
