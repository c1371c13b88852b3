// Real-time set-up: mlockall for the process, SCHED_FIFO for a timing-critical thread (beacond's
// scheduler, lpsd's loop), when permitted.
#pragma once

#include <string>

namespace lps::rt {

// Both return true on success; on failure `why` says what the kernel answered.
bool lock_memory(std::string& why);
bool make_current_thread_fifo(int priority, std::string& why);

}  // namespace lps::rt
