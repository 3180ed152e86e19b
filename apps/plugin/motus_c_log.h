// The C ABI's logging: the runtime's logger (runtime/logger.h) routed to the host's motus_log_fn
// (or stderr); spdlog's default logger is left to the host.
#pragma once
#include "include/motus.h"

namespace motus::capi {

// Installs the routing sink (idempotent); call before the library starts threads.
void install_log_sink();
// motus_log_set.
int set_log(motus_log_fn fn, void* user, int min_level);

}  // namespace motus::capi
