#pragma once
// Threads that serve an observer (the operator view, its map sampler's
// consumers) and must never take a core from the SLAM. On a 2-core robot
// computer the frontend's two lanes already need both cores, so any extra
// runnable thread at normal priority lands on the critical path; a thread
// under Linux's SCHED_IDLE policy runs only on a core nothing else wants.
//
// Threads it creates later inherit the policy (pthread's default
// PTHREAD_INHERIT_SCHED), which is how a library's thread pool (httplib's)
// becomes idle-priority without being touched.

namespace firebot {

// Names the calling thread for top -H, perf and gdb (whose time it is); the
// kernel keeps at most 15 characters.
void name_this_thread(const char* name);

// Names the calling thread (shown by top -H, perf, gdb; at most 15
// characters are kept) and moves it to the idle scheduling class. Returns
// false where the policy could not be applied (not Linux, or refused); the
// thread then just runs at its old priority.
bool become_background_thread(const char* name);

// True when the calling thread runs under the idle scheduling class.
bool is_background_thread();

}  // namespace firebot
