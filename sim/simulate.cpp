// bsw_simulate: runs a scenario with every agent in one process and writes a run folder.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "bsw/process.hpp"
#include "bsw/run_policy.hpp"
#include "bsw/simulator.hpp"

namespace {

void print_summary(const bsw::RunSummary& r) { std::fputs(bsw::summary_table(r).c_str(), stdout); }

std::string num(double v) {
  std::string out;
  bsw::append_number(out, v);
  return out;
}

/// --check: the scenario's analysis (bsw/analysis.hpp), one line per check, named and written as
/// in summary.json's "checks" (shortest round-trip numbers).
void print_checks(const bsw::Scenario& s) {
  const bsw::ScenarioChecks& c = s.checks;
  std::printf("%s: %zu agents, %zu edges\n", s.name.c_str(), s.agents.size(), s.graph.edges().size());
  std::printf("rigidity: infinitesimally_rigid %s, rank %d, expected_rank %d, method %s\n", c.rigidity.rigid ? "true" : "false",
              c.rigidity.rank, c.rigidity.expected_rank, c.rigidity.method.c_str());
  std::printf("uniqueness: unique %s, b_ff_min_pivot_ratio %s\n", c.unique ? "true" : "false", num(c.b_ff_min_pivot_ratio).c_str());
  std::printf("feedforward: nu_min %s, lag_s %s, limit_s %s\n", num(c.ff_nu_min).c_str(), num(c.ff_lag_s).c_str(),
              num(c.ff_lag_limit_s).c_str());
  std::printf("attitude_sync: mu_min %s, slow_rate %s, lambda_max %s, zoh %s\n", num(c.sync_mu_min).c_str(),
              num(c.sync_slow_rate).c_str(), num(c.sync_lambda_max).c_str(), num(c.sync_zoh).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Runs a formation scenario with every agent in one process (deterministic) and writes a run folder: agents.csv, edges.csv, summary.json, scenario.yaml."};
  std::string scenario_path, out_dir, log_level = "info";
  double log_hz = 0.0, duration = 0.0;
  bool quiet = false, check_only = false, describe = false;
  std::vector<std::string> commands;
  app.add_option("scenario", scenario_path, "Scenario file (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out_dir, "Run folder to write (created if missing); none when omitted");
  app.add_option("--log-hz", log_hz, "Logging rate [Hz] (default: the scenario's rates.log_hz); must divide the control rate")->check(CLI::PositiveNumber);
  app.add_option("--duration", duration, "Simulated time [s] (default: the scenario's duration)")->check(CLI::PositiveNumber);
  app.add_flag("--quiet,-q", quiet, "No progress line");
  app.add_flag("--check", check_only, "Only load and validate the scenario, print its structural checks (as in summary.json) and exit");
  app.add_flag("--describe", describe, "Only load the scenario and print one line per agent, 'ID ROLE' (for scripts), and exit");
  app.add_option("--command", commands,
                 "An operator command at a simulated time, as bsw_command gives it to a DDS swarm: hold@SECONDS, "
                 "resume@SECONDS or land@SECONDS (repeatable; applied in order)");
  bsw::LinkOverrides link;
  bsw::add_link_options(app, link);
  bsw::add_log_level_option(app, log_level);
  BSW_CLI_PARSE(app, argc, argv);
  bsw::set_up_logging(log_level);

  std::optional<bsw::Scenario> loaded = bsw::load_scenario_or_report(scenario_path);
  if (!loaded || !bsw::apply_link_overrides(*loaded, link)) return bsw::kExitRefused;
  const bsw::Scenario& s = *loaded;
  if (describe) {
    for (const auto& a : s.agents) std::printf("%d %s\n", a.id, a.role == bsw::Role::leader ? "leader" : "follower");
    return 0;
  }
  for (const auto& w : s.warnings) spdlog::warn("{}: {}", scenario_path, w);
  spdlog::info("{}: {} agents, {} edges; rigid: {} (rank {} of {}), unique: {}, feed-forward lag {:.3g} s (limit {:.3g} s), attitude sync rate {:.3g} 1/s",
               s.name, s.agents.size(), s.graph.edges().size(), s.checks.rigidity.rigid, s.checks.rigidity.rank,
               s.checks.rigidity.expected_rank, s.checks.unique, s.checks.ff_lag_s, s.checks.ff_lag_limit_s, s.checks.sync_slow_rate);
  if (check_only) {
    print_checks(s);
    return 0;
  }

  bsw::SimOptions opt;
  if (!out_dir.empty()) opt.out_dir = out_dir;
  if (log_hz > 0.0) opt.log_hz = log_hz;
  if (duration > 0.0) opt.duration_s = duration;
  try {
    if (log_hz > 0.0) bsw::check_log_rate(s.rates.control_hz, log_hz);
    for (const auto& c : commands) opt.commands.push_back(bsw::parse_timed_command(c, s.rates.control_hz));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return bsw::kExitRefused;
  }
  // Ctrl-C or SIGTERM ends the run cleanly: the run folder gets what was simulated and a summary.
  bsw::install_shutdown_handlers();
  opt.stop = bsw::shutdown_flag();
  const double total = opt.duration_s.value_or(s.duration_s);
  const bool tty = isatty(fileno(stderr)) != 0;
  opt.progress = [&](double t, double mb, double ma) {
    if (quiet) return;
    // A live line on a terminal; every 10 % otherwise (logs, CI).
    const int percent = static_cast<int>(std::lround(100.0 * t / total));
    if (tty || percent % 10 == 0) {
      std::fprintf(stderr, "%s  t = %7.2f / %.0f s  max bearing error %.3e  max attitude error %.3e%s", tty ? "\r" : "",
                   t, total, mb, ma, tty && t < total ? "" : "\n");
    }
  };
  return bsw::run_guarded("bsw_simulate", [&] {
    const bsw::RunSummary r = bsw::simulate(s, opt);
    if (r.outcome == bsw::Outcome::interrupted) std::fprintf(stderr, "\ninterrupted at t = %.3f s\n", r.t_end);
    print_summary(r);
    if (!out_dir.empty()) std::printf("run folder: %s\n", out_dir.c_str());
    return bsw::exit_status(r);
  });
}
