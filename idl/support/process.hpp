// The skeleton every DDS process shares: its common options, logging, scenario loading, signal
// handling and the mapping of failures to exit statuses (2 refused input, 3 runtime error).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/scenario.hpp"
#include "dds.hpp"
#include "realtime.hpp"

namespace bsw::dds {

struct ProcessOptions {
  std::string scenario;
  int domain = 0;
  std::string qos_file = BSW_DEFAULT_QOS_FILE;
  std::string clock = "real";
  std::string log_level = "info";
  double duration = 0.0;
  int rt_priority = 0;  ///< SCHED_FIFO priority of the real-time loop, 0 = normal scheduling
  double start_at = 0.0;  ///< real time: the run's common start [s since the Unix epoch], 0 = none
};

inline void add_process_options(CLI::App& app, ProcessOptions& o, const std::string& clock_help,
                                const std::string& duration_help) {
  app.add_option("--scenario", o.scenario, "Scenario file (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--qos-file", o.qos_file, "QoS profile file (Fast DDS XML)")->check(CLI::ExistingFile);
  app.add_option("--clock", o.clock, clock_help)->check(CLI::IsMember({"sim", "real"}));
  app.add_option("--duration", o.duration, duration_help)->check(CLI::PositiveNumber);
  app.add_option("--log-level", o.log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
  app.add_option("--start-at", o.start_at,
                 "Real time: the run's common start, in seconds since the Unix epoch on the system clock (date +%s.%N); "
                 "give every process of a run the same value (hosts need synchronized clocks). Default: each starts "
                 "when its peers are discovered")
      ->check(CLI::NonNegativeNumber);
}

/// The steady-clock instant of a wall-clock start time (seconds since the Unix epoch).
inline std::chrono::steady_clock::time_point steady_at(double unix_s) {
  const double from_now = unix_s - std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(from_now));
}

/// --rt-priority, for the processes that run a fixed-rate loop in real time.
inline void add_rt_priority_option(CLI::App& app, ProcessOptions& o) {
  app.add_option("--rt-priority", o.rt_priority,
                 "Real time: run the loop thread under SCHED_FIFO at this priority (1-99); "
                 "needs root or CAP_SYS_NICE. 0: normal scheduling")
      ->check(CLI::Range(0, 99));
}

/// Sleeps until t, or until a shutdown is requested (checked every 50 ms).
inline void wait_until(std::chrono::steady_clock::time_point t) {
  while (!shutdown_requested() && std::chrono::steady_clock::now() < t) {
    sleep_until(std::min(t, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
  }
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

/// After parsing: sets up logging, loads the scenario (false, with the error printed, when it is
/// refused) and installs the SIGINT/SIGTERM handlers.
inline bool start_process(const ProcessOptions& o, Scenario* s) {
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  try {
    *s = load_scenario(o.scenario);
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
  install_shutdown_handlers();
  return true;
}

/// Runs f() and maps an exception to exit status 3 with its message.
template <class F> int run_guarded(const char* who, F&& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: %s\n", who, e.what());
    return 3;
  }
}

}  // namespace bsw::dds
