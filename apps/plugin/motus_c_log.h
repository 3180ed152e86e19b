// The C ABI's logging: spdlog's default logger routed to the host's motus_log_fn (or stderr).
#pragma once
#include "include/motus.h"

namespace motus::capi {

// Installs the routing sink (idempotent); call before the library starts threads.
void install_log_sink();
// motus_log_set.
int set_log(motus_log_fn fn, void* user, int min_level);

}  // namespace motus::capi
