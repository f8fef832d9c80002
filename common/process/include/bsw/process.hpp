// The skeleton every executable shares, with or without DDS: logging, loading the scenario,
// Ctrl-C and SIGTERM, and the mapping of failures to exit statuses. Host plumbing, not control
// math: the library bearingswarm::process, beside the core (which it uses) and not installed.
#pragma once

#include <atomic>
#include <cstdio>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "bsw/scenario.hpp"

namespace bsw {

/// Exit statuses shared by every executable (a run's own outcomes are in run_policy.hpp).
inline constexpr int kExitRefused = 2;       ///< bad input: a scenario, an option, a file
inline constexpr int kExitRuntimeError = 3;  ///< the run could not be carried out

/// The facts that the executables and the launcher (scripts/bswlaunch) must agree on, taken from
/// the constants that the code itself uses: the exit statuses above and the run policy's
/// (run_policy.hpp: exit_status of each outcome), the run policy's timeouts and the sample
/// check's clock limits (sample_check.hpp). A section is a
/// name and its members (name, number); `more` adds sections (node.hpp: the DDS port rule and the
/// silent-pair mend). Printed by --describe as one JSON object: {"format": 1, SECTION: {...}}.
using FactSection = std::pair<std::string, std::vector<std::pair<std::string, double>>>;
std::string facts_json(const std::vector<FactSection>& more = {});

/// --describe: prints facts_json(more) on stdout and exits 0, before any other option is checked
/// (no scenario needed), so that a launcher reads the facts of the very executables it runs.
void add_describe_option(CLI::App& app, std::vector<FactSection> more = {});

/// CLI11's exit for a parse outcome, with the project's statuses: --help 0, and every refused
/// option (unknown, missing, out of range, a file that does not exist) kExitRefused rather than
/// CLI11's own codes (105, 106, ...). CLI11 prints its message as usual.
inline int cli_exit(const CLI::App& app, const CLI::ParseError& e) { return app.exit(e) == 0 ? 0 : kExitRefused; }

/// CLI11_PARSE with cli_exit's statuses: use it in main().
#define BSW_CLI_PARSE(app, argc, argv)           \
  try {                                          \
    (app).parse((argc), (argv));                 \
  } catch (const CLI::ParseError& parse_error) { \
    return ::bsw::cli_exit((app), parse_error);  \
  }

/// The options of a process that runs a scenario's loop.
struct ProcessOptions {
  std::string scenario;
  std::string log_level = "info";
  double duration = 0.0;  ///< [s] of simulated time; 0 = the scenario's
  int rt_priority = 0;    ///< SCHED_FIFO priority of the real-time loop, 0 = normal scheduling
};

/// Command-line overrides of the scenario's link faults (link.hpp), for every process that runs
/// agents or records a run: they must all be given the same.
struct LinkOverrides {
  std::optional<double> drop, burst_length;
  std::optional<int> delay_periods;
};
/// --link-drop, --link-burst, --link-delay.
void add_link_options(CLI::App& app, LinkOverrides& o);
/// Applies them (set_link: validated, analysis run again); false, with the reason on stderr, when
/// they are refused (the caller exits with kExitRefused).
bool apply_link_overrides(Scenario& s, const LinkOverrides& o);

/// --log-level (trace, debug, info, warn, error).
void add_log_level_option(CLI::App& app, std::string& level);
/// --rt-priority, for the processes that run a fixed-rate loop in real time.
void add_rt_priority_option(CLI::App& app, int& priority);

/// The level and the one log line format of every process.
void set_up_logging(const std::string& level);

/// The scenario at `path`, or nothing, with the loader's error printed as "error: FILE: FIELD:
/// REASON" (the caller exits with kExitRefused).
std::optional<Scenario> load_scenario_or_report(const std::string& path);

/// SIGINT and SIGTERM set a flag that every loop polls (no work in the signal handler); SIGPIPE is
/// ignored, so that a closed stdout fails a write instead of killing a process before it has
/// written its results.
void install_shutdown_handlers();
bool shutdown_requested();
/// The flag itself, for loops in the core that take one (SimOptions::stop).
const std::atomic<bool>* shutdown_flag();

/// Runs f() and maps an exception to kExitRuntimeError, with its message on stderr.
/// An input refused while running (a QoS file that does not load, a profile it lacks): exit
/// kExitRefused, like an input refused before.
struct RefusedInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class F> int run_guarded(const char* who, F&& f) {
  try {
    return f();
  } catch (const RefusedInput& e) {
    std::fprintf(stderr, "error: %s: %s\n", who, e.what());
    return kExitRefused;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: %s\n", who, e.what());
    return kExitRuntimeError;
  }
}

}  // namespace bsw
