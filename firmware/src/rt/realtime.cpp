// Real-time set-up.
#include "rt/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace lps::rt {

bool lock_memory(std::string& why) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return true;
  why = std::strerror(errno);
  return false;
}

bool make_current_thread_fifo(int priority, std::string& why) {
  sched_param p{};
  p.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  if (rc == 0) return true;
  why = std::strerror(rc);
  return false;
}

}  // namespace lps::rt
