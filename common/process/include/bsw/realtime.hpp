// Real-time scheduling of a control loop on Linux: an absolute-deadline sleep on the monotonic
// clock, SCHED_FIFO for the calling thread when asked, and the common start of a run's processes
// on one grid of control periods. Host plumbing, not control math (bearingswarm::process).
#pragma once

#include <sys/prctl.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <pthread.h>
#include <sched.h>
#include <string>

#include <spdlog/spdlog.h>

#include "bsw/process.hpp"

namespace bsw {

/// Now on std::chrono::steady_clock, in seconds: the time base of the run policy's liveness
/// judgements (Liveness, PeerWatch) in a process.
inline double steady_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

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
/// mlockall faults in every thread stack and shared-memory segment of the process, which stalls
/// the first step when many processes share a host (BENCHMARKS.md, "Overload"), and nothing here
/// pages out anyway.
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

/// A control loop's scheduling for the guard's life: make_loop_thread_realtime(priority) (a
/// refusal is logged, and the loop runs with normal scheduling), then normal scheduling again.
/// The DDS teardown after the loop must not run at real-time priority: Fast DDS 2.9 cancels a
/// departed peer's lease timer without waiting for a callback already under way
/// (PDP::check_remote_participant_liveliness), and a SCHED_FIFO thread that preempts that
/// callback makes the race likely when many participants leave at once (an assertion aborts the
/// process; BENCHMARKS.md, "The swarm over DDS").
class LoopScheduling {
 public:
  LoopScheduling(int priority, const std::string& who) {
    const std::string err = make_loop_thread_realtime(priority);
    if (!err.empty()) spdlog::warn("{}: normal scheduling ({})", who, err);
    fifo_ = priority > 0 && err.empty();
  }
  ~LoopScheduling() {
    if (!fifo_) return;
    sched_param sp{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  }
  LoopScheduling(const LoopScheduling&) = delete;
  LoopScheduling& operator=(const LoopScheduling&) = delete;

 private:
  bool fifo_ = false;
};

/// Sleeps until t, or until a shutdown is requested (checked every 50 ms).
inline void wait_until(std::chrono::steady_clock::time_point t) {
  while (!shutdown_requested() && std::chrono::steady_clock::now() < t) {
    sleep_until(std::min(t, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
  }
}

/// The wall clock [s since the Unix epoch]: the stamps of real-time samples.
inline double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The steady-clock instant of a wall-clock start time (seconds since the Unix epoch).
inline std::chrono::steady_clock::time_point steady_at(double unix_s) {
  const double from_now = unix_s - unix_now_s();
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(from_now));
}

/// Real time under a common start: waits for t_start, then returns the step this process runs
/// first on the common grid t_start + k period, and its instant, once that instant has come. Up
/// to a second late (a slow wake-up on a loaded machine) that is step 0 at t_start, and the loop
/// catches up; a process that comes later joins at the next grid point (and says so), so that
/// its step k is still everyone's step k.
struct GridStart {
  std::int64_t k = 0;
  std::chrono::steady_clock::time_point at;
};
inline GridStart join_common_start(const std::string& who, std::chrono::steady_clock::time_point t_start,
                                   std::chrono::steady_clock::duration period) {
  wait_until(t_start);
  const auto late = std::chrono::steady_clock::now() - t_start;
  if (late < std::chrono::seconds(1)) return {0, t_start};
  const std::int64_t k = late / period + 1;
  spdlog::warn("{}: {:.2f} s after the common start: joining at step {}", who,
               std::chrono::duration<double>(late).count(), k);
  wait_until(t_start + k * period);
  return {k, t_start + k * period};
}

}  // namespace bsw
