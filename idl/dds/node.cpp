#include "dds/node.hpp"

#include <cstdio>
#include <filesystem>
#include <system_error>
#include <utility>

#include <spdlog/spdlog.h>

#include "bsw/realtime.hpp"
#include "bsw/run_policy.hpp"

namespace bsw::dds {

std::string default_qos_file() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path qos = exe.parent_path().parent_path() / "share" / "bearingswarm" / "bearingswarm_qos.xml";
  return std::filesystem::is_regular_file(qos, ec) ? qos.string() : std::string();
}

void add_qos_option(CLI::App& app, std::string& qos_file) {
  app.add_option("--qos-file", qos_file,
                 "QoS profile file (Fast DDS XML); default: share/bearingswarm/bearingswarm_qos.xml beside this "
                 "executable's folder, installed with it")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
}

bool check_qos_file(const std::string& qos_file) {
  if (!qos_file.empty()) return true;
  std::fprintf(stderr,
               "error: no QoS file: none installed in share/bearingswarm beside this executable's folder; "
               "give one with --qos-file (the project's is idl/bearingswarm_qos.xml)\n");
  return false;
}

void add_node_options(CLI::App& app, NodeOptions& o, const std::string& clock_help, const std::string& duration_help) {
  app.add_option("--scenario", o.scenario, "Scenario file (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, PortRule::kMaxDomain))->capture_default_str();
  add_qos_option(app, o.qos_file);
  app.add_option("--clock", o.clock, clock_help)->check(CLI::IsMember({"sim", "real"}))->capture_default_str();
  app.add_option("--duration", o.duration, duration_help)->check(CLI::PositiveNumber);
  add_log_level_option(app, o.log_level);
  app.add_option("--start-at", o.start_at,
                 "Real time: the run's common start, in seconds since the Unix epoch on the system clock (date +%s.%N); "
                 "give every process of a run the same value (hosts need synchronized clocks). Default: each starts "
                 "when its peers are discovered")
      ->check(CLI::NonNegativeNumber);
  add_link_options(app, o.link);
  add_secure_option(app, o.secure, "its own (agent<id>, leader or monitor)");
  add_describe_option(app, dds_facts());
}

std::vector<FactSection> dds_facts() {
  return {{"dds",
           {{"port_base", PortRule::kPortBase},
            {"domain_id_gain", PortRule::kDomainIdGain},
            {"participant_id_gain", PortRule::kParticipantIdGain},
            {"offset_d0", PortRule::kOffsetMetaMulticast},
            {"offset_d1", PortRule::kOffsetMetaUnicast},
            {"offset_d2", PortRule::kOffsetUserMulticast},
            {"offset_d3", PortRule::kOffsetUserUnicast},
            {"max_domain", PortRule::kMaxDomain}}},
          {"silent_pair",
           {{"after_s", kSilentPair_s},
            {"spread_s", kSilentPairSpread_s},
            {"step_s", kSilentPairStep_s},
            {"reopen_lead_s", kReopenLead_s}}}};
}

void add_secure_option(CLI::App& app, std::string& dir, const std::string& identity) {
  app.add_option("--secure", dir,
                 "DDS-Security on: the credentials directory (scripts/make_credentials.sh); this process holds " + identity +
                     " identity there, and meets only participants the same CA admitted. Default: security off")
      ->check(CLI::ExistingDirectory);
}

bool start_node(const NodeOptions& o, Scenario* s) {
  set_up_logging(o.log_level);
  if (!check_qos_file(o.qos_file)) return false;
  std::optional<Scenario> loaded = load_scenario_or_report(o.scenario);
  if (!loaded || !apply_link_overrides(*loaded, o.link)) return false;
  *s = std::move(*loaded);
  install_shutdown_handlers();
  return true;
}

SampleGate::SampleGate(std::string who, const NodeOptions& o, const Scenario& s)
    : who_(std::move(who)), lockstep_(o.timing() == Timing::lockstep), hz_(s.rates.control_hz), start_at_(o.start_at),
      k_end_(end_step(o.duration > 0 ? o.duration : s.duration_s, s.rates.control_hz)) {}

std::optional<Reject> SampleGate::header(std::uint64_t sender, std::uint64_t step, double stamp_s, int owner,
                                         std::int64_t k_ref) const {
  const double now = lockstep_ ? 0.0 : unix_now_s();
  const StepWindow w = receiver_window(lockstep_, k_ref, hz_, k_end_, start_at_, now);
  return check_header(sender, step, stamp_s, owner, w, StampRule{lockstep_, hz_, now});
}

bool SampleGate::accept(Topic topic, int owner, std::optional<Reject> header, std::optional<Reject> value) {
  const std::optional<Reject> r = header ? header : value;
  if (!r) return true;
  if (counts_.add(*r)) {
    spdlog::warn("{}: rejected a sample on {}: {} (the first of its cause; every one is counted, none is used)", who_,
                 topic_name(topic, owner), reject_name(*r));
  }
  return false;
}

}  // namespace bsw::dds
