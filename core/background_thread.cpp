#include "core/background_thread.h"

#include <pthread.h>
#include <sched.h>

#include <cstring>
#include <string>

namespace firebot {

void name_this_thread(const char* name) {
  const std::string short_name = std::string(name).substr(0, 15);  // the kernel's limit (16 with the NUL)
  pthread_setname_np(pthread_self(), short_name.c_str());
}

bool become_background_thread(const char* name) {
  name_this_thread(name);
#ifdef SCHED_IDLE
  sched_param param{};
  param.sched_priority = 0;  // the only priority SCHED_IDLE takes
  return pthread_setschedparam(pthread_self(), SCHED_IDLE, &param) == 0;
#else
  return false;
#endif
}

bool is_background_thread() {
#ifdef SCHED_IDLE
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return false;
  return policy == SCHED_IDLE;
#else
  return false;
#endif
}

}  // namespace firebot
