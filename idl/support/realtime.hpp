// Real-time scheduling of a control loop on Linux: an absolute-deadline sleep on the monotonic
// clock and, when asked, SCHED_FIFO for the calling thread. This is host
// plumbing, not control math, so it lives beside the DDS support code.
#pragma once

#include <sys/prctl.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <pthread.h>
#include <sched.h>
#include <string>

namespace bsw::dds {

/// Sleeps until `t` on CLOCK_MONOTONIC (std::chrono::steady_clock on Linux) with an absolute
/// deadline, so a late wake-up does not shift every later period.
inline void sleep_until(std::chrono::steady_clock::time_point t) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

/// Prepares the calling thread to run a fixed-rate loop: the kernel's timer slack (50 us by
/// default) is cut to 1 us, and with priority > 0 the thread gets SCHED_FIFO at that priority.
/// Threads created earlier (the DDS middleware's) keep normal scheduling. Memory is not locked:
/// mlockall faults in every thread stack and shared-memory segment of the process, which in a
/// 32-agent run on one host stalled the loops for seconds, and nothing here pages out anyway.
/// Returns an empty string, or why the request failed (no privilege: run as root or grant
/// CAP_SYS_NICE and an rtprio limit); the loop then runs with normal scheduling.
inline std::string make_loop_thread_realtime(int priority) {
  prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
  if (priority <= 0) return {};
  sched_param sp{};
  sp.sched_priority = priority;
  if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0) {
    return std::string("SCHED_FIFO priority ") + std::to_string(priority) + ": " + std::strerror(rc);
  }
  return {};
}

}  // namespace bsw::dds
