// Lowering the calling thread's priority so the motion threads win on a busy machine.
#pragma once

namespace motus {

// `nice` as on Linux (per thread there: 1..19, higher gives way more). Windows has no nice
// levels: any positive value makes the thread THREAD_PRIORITY_BELOW_NORMAL. Best effort.
void lower_this_thread_priority(int nice);

}  // namespace motus
