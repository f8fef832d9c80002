// The skeleton every DDS process shares: its common options, logging, scenario loading, signal
// handling and the mapping of failures to exit statuses (2 refused input, 3 runtime error).
#pragma once

#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/scenario.hpp"
#include "dds.hpp"

namespace bsw::dds {

struct ProcessOptions {
  std::string scenario;
  int domain = 0;
  std::string qos_file = BSW_DEFAULT_QOS_FILE;
  std::string clock = "real";
  std::string log_level = "info";
  double duration = 0.0;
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
