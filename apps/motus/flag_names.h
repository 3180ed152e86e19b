// The CLI's words for the runtime's parameters: an ArgumentError names "precision", the user
// typed --precision. One table, read where the CLI reports a runtime error (main.cpp).
#pragma once
#include <string>

namespace motus::cli {

// The flag that sets runtime parameter `param`; `param` itself when no flag does (or when the
// caller already passed the flag as the parameter's name).
std::string flag_for(const std::string& param);

}  // namespace motus::cli
