#pragma once
// Helpers for the pipeline's threads: names (visible in top -H and gdb), SCHED_FIFO
// priority and CPU affinity. Results are returned as text, never thrown: a drone without
// CAP_SYS_NICE still runs, and the daemon logs why it runs without real-time priority.
#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace uvdar::pipeline {

inline void name_this_thread(const char* name) {
  char buf[16];
  std::strncpy(buf, name, sizeof buf - 1);
  buf[sizeof buf - 1] = 0;
  pthread_setname_np(pthread_self(), buf);
}

// priority 0 leaves the thread in the normal scheduler. Returns empty on success.
inline std::string make_this_thread_realtime(int priority, int cpu) {
  std::string err;
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      err = std::string("SCHED_FIFO priority ") + std::to_string(priority) + ": " + std::strerror(rc) +
            (rc == EPERM ? " (needs CAP_SYS_NICE or LimitRTPRIO in the unit)" : "");
  }
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set); rc != 0)
      err += (err.empty() ? "" : "; ") + std::string("affinity to CPU ") + std::to_string(cpu) + ": " +
             std::strerror(rc);
  }
  return err;
}

}  // namespace uvdar::pipeline
