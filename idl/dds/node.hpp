// What every DDS process of the swarm (agent, leader, monitor, operator) adds to the process
// skeleton (bsw/process.hpp): the domain, the QoS file, the clock and the common start.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bsw/process.hpp"
#include "bsw/sample_check.hpp"
#include "bsw/scenario.hpp"
#include "dds/participant.hpp"
#include "dds/topics.hpp"

namespace bsw::dds {

/// The QoS file used when none is given: bearingswarm_qos.xml in share/bearingswarm beside the
/// executable's bin folder, where `cmake --install` puts it (and where the build tree has a copy:
/// build/share/bearingswarm, beside build/agent/, build/leader/ ...). Empty when there is none.
std::string default_qos_file();

/// --qos-file, defaulting to default_qos_file().
void add_qos_option(CLI::App& app, std::string& qos_file);
/// --secure DIR: the credentials directory, `identity` the one this process holds there.
void add_secure_option(CLI::App& app, std::string& dir, const std::string& identity);
/// Refuses (false, with the reason on stderr) a QoS file that is empty or missing: the one
/// message a user sees when neither --qos-file nor an installed file is there.
bool check_qos_file(const std::string& qos_file);

struct NodeOptions : ProcessOptions {
  int domain = 0;
  std::string qos_file = default_qos_file();
  std::string clock = "real";
  double start_at = 0.0;  ///< real time: the run's common start [s since the Unix epoch], 0 = none
  LinkOverrides link;     ///< the same in every process of a run
  std::string secure;     ///< DDS-Security's credentials directory (security.hpp); empty: off
  std::string identity;   ///< the identity this process holds there (each executable sets its own)

  Timing timing() const { return clock == "sim" ? Timing::lockstep : Timing::realtime; }
  ParticipantOptions participant(const std::string& name, const std::string& user_data = {}) const {
    ParticipantOptions p;
    p.domain = domain, p.qos_file = qos_file, p.name = name, p.timing = timing(), p.user_data = user_data;
    if (!secure.empty()) p.security = {secure, identity};
    return p;
  }
};

/// The DDS facts that --describe adds to the process skeleton's (process.hpp: facts_json): the
/// port rule (participant.hpp: PortRule) and the silent-pair mend's times.
std::vector<FactSection> dds_facts();

/// --describe (process.hpp), --scenario, --domain, --qos-file, --clock, --duration, --log-level, --start-at, --link-*, --secure.
void add_node_options(CLI::App& app, NodeOptions& o, const std::string& clock_help, const std::string& duration_help);

/// After parsing: sets up logging, checks the QoS file, loads the scenario and applies the link
/// overrides (false, with the error printed, when any is refused: exit kExitRefused) and installs
/// the shutdown handlers.
bool start_node(const NodeOptions& o, Scenario* s);

/// What every listener of a node does with a received sample: the core's check
/// (bsw/sample_check.hpp) with this node's clock, run end and common start, and what it refused,
/// counted by cause, the first of each cause logged with the topic it came on. Not thread-safe:
/// listeners call it under the lock that guards what they store.
class SampleGate {
 public:
  /// `who` names the node in the log ("agent 3", "monitor").
  SampleGate(std::string who, const NodeOptions& o, const Scenario& s);

  /// The header check of a sample claimed by agent `owner` (the topic's), against the window
  /// around reference step k_ref (receiver_window: the receiver's own step in lockstep; -1, none).
  std::optional<Reject> header(std::uint64_t sender, std::uint64_t step, double stamp_s, int owner, std::int64_t k_ref) const;
  /// Whether a sample passed both checks; a rejected one is counted and never used.
  bool accept(Topic topic, int owner, std::optional<Reject> header, std::optional<Reject> value);

  const RejectCounts& rejected() const { return counts_; }
  std::int64_t k_end() const { return k_end_; }

 private:
  std::string who_;
  bool lockstep_;
  double hz_, start_at_;
  std::int64_t k_end_;
  RejectCounts counts_;
};

}  // namespace bsw::dds
