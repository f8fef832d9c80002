#include "bsw/process.hpp"

#include <csignal>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "bsw/run_policy.hpp"
#include "bsw/sample_check.hpp"

namespace bsw {

namespace {

/// The exit status exit_status() gives a run of outcome `o` (passing or not, for completed).
int outcome_status(Outcome o, bool pass) {
  RunSummary r;
  r.outcome = o;
  r.final.measured = pass;
  r.final.threshold_bearing = r.final.threshold_attitude = 1.0;
  return exit_status(r);
}

std::string json_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

std::string facts_json(const std::vector<FactSection>& more) {
  std::vector<FactSection> sections = {
      {"exit",
       {{"refused", kExitRefused},
        {"runtime_error", kExitRuntimeError},
        {"passed", outcome_status(Outcome::completed, true)},
        {"failed", outcome_status(Outcome::completed, false)},
        {"lost", outcome_status(Outcome::lost, false)},
        {"landed", outcome_status(Outcome::landed, false)},
        {"interrupted", outcome_status(Outcome::interrupted, false)}}},
      {"run_policy",
       {{"liveness_timeout_s", kLivenessTimeout_s},
        {"status_period_s", kStatusPeriod_s},
        {"stall_timeout_s", kStallTimeout_s},
        {"join_timeout_s", kJoinTimeout_s},
        {"swarm_silence_timeout_s", kSwarmSilenceTimeout_s}}},
      {"sample_check", {{"stamp_tolerance_s", kStampTolerance_s}, {"step_window_s", kStepWindow_s}}},
  };
  sections.insert(sections.end(), more.begin(), more.end());
  std::string out = "{\"format\": 1";
  for (const auto& [name, members] : sections) {
    out += ", \"" + name + "\": {";
    for (size_t i = 0; i < members.size(); ++i) {
      out += (i ? ", \"" : "\"") + members[i].first + "\": " + json_number(members[i].second);
    }
    out += "}";
  }
  return out + "}\n";
}

void add_describe_option(CLI::App& app, std::vector<FactSection> more) {
  app.add_flag_callback(
      "--describe",
      [more = std::move(more)] {
        std::fputs(facts_json(more).c_str(), stdout);
        throw CLI::Success();
      },
      "Print the facts a launcher needs of this executable (exit statuses, run-policy timeouts, the DDS port "
      "rule) as one JSON object, and exit");
}

void add_log_level_option(CLI::App& app, std::string& level) {
  app.add_option("--log-level", level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}));
}

void add_rt_priority_option(CLI::App& app, int& priority) {
  app.add_option("--rt-priority", priority,
                 "Real time: run the loop thread under SCHED_FIFO at this priority (1-99); "
                 "needs root or CAP_SYS_NICE. 0: normal scheduling")
      ->check(CLI::Range(0, 99));
}

void add_link_options(CLI::App& app, LinkOverrides& o) {
  app.add_option("--link-drop", o.drop,
                 "Link faults: the fraction of every neighbour sample lost (broadcast and measurement, each its own "
                 "seeded draws), in [0, 1), on every link (link.edges' own too); default: the scenario's");
  app.add_option("--link-burst", o.burst_length,
                 "Link faults: losses come in bursts of this mean length [samples]; 0: independent; on every link "
                 "(link.edges' own too); default: the scenario's");
  app.add_option("--link-delay", o.delay_periods,
                 "Link faults: every sample is usable this many control periods after it was sent (at most "
                 "link.max_age_periods), on every link (link.edges' own too); default: the scenario's");
}

bool apply_link_overrides(Scenario& s, const LinkOverrides& o) {
  if (!o.drop && !o.burst_length && !o.delay_periods) return true;
  // Every link: the scenario's default and the links with faults of their own alike.
  const auto apply = [&](LinkFaults& f) {
    if (o.drop) f.drop = *o.drop;
    if (o.burst_length) f.burst_length = *o.burst_length;
    if (o.delay_periods) f.delay_periods = *o.delay_periods;
  };
  LinkParams link = s.link;
  apply(link.faults);
  std::vector<EdgeLinkFaults> edges = s.link_edges;
  for (EdgeLinkFaults& e : edges) apply(e.faults);
  try {
    set_link(s, link, edges, "command line");
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
  return true;
}

void set_up_logging(const std::string& level) {
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
}

std::optional<Scenario> load_scenario_or_report(const std::string& path) {
  try {
    return load_scenario(path);
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return std::nullopt;
  }
}

namespace {
std::atomic<bool> g_shutdown{false};
extern "C" void on_signal(int) { g_shutdown.store(true); }
}  // namespace

void install_shutdown_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
}
bool shutdown_requested() { return g_shutdown.load(); }
const std::atomic<bool>* shutdown_flag() { return &g_shutdown; }

}  // namespace bsw
