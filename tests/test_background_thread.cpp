#include <catch2/catch.hpp>

#include <pthread.h>

#include <string>
#include <thread>

#include "core/background_thread.h"

using firebot::become_background_thread;
using firebot::is_background_thread;

namespace {
std::string this_thread_name() {
  char name[32] = {};
  pthread_getname_np(pthread_self(), name, sizeof name);
  return name;
}
}  // namespace

TEST_CASE("a background thread runs at idle priority under its (shortened) name and threads it makes inherit the policy") {
  bool applied = false, idle = false, child_idle = false, parent_normal = true;
  std::string name;
  parent_normal = !is_background_thread();
  std::thread worker([&] {
    applied = become_background_thread("view-stream-with-a-long-name");
    idle = is_background_thread();
    name = this_thread_name();
    // A pool a library creates from this thread gets the policy without being touched.
    std::thread child([&] { child_idle = is_background_thread(); });
    child.join();
  });
  worker.join();
  CHECK(parent_normal);
  CHECK(name == "view-stream-wit");  // the kernel keeps 15 characters
#ifdef __linux__
  CHECK(applied);  // any process may lower its own threads' priority
  CHECK(idle);
  CHECK(child_idle);
#endif
  CHECK(!is_background_thread());  // the caller's own thread is untouched
}
