// The documents DDS-Security's access control reads, written from a scenario and the topic
// registry (topics.hpp), so that no topic name is spelled twice: the governance (the same for
// every participant) and one grant per identity (security.hpp), what it may publish and
// subscribe to. scripts/make_credentials.sh signs them with the swarm's CA.
//
// The roles:
//   agent<i>  publishes its own topics (state, measurements, truth, status, actuators);
//             subscribes to its neighbours' state, truth and status, its own status (a
//             replacement checks that the agent it replaces is gone), every leader's reference
//             and the swarm's command
//   leader    publishes every leader agent's reference; subscribes to those agents' state and
//             status and to the command
//   monitor   subscribes to every topic of every agent; publishes only the summary
//   operator  publishes only the command (bsw_command); subscribes to the summary
// Everything a grant does not name is denied.
#pragma once

#include <string>
#include <vector>

#include "bsw/scenario.hpp"

namespace bsw::dds {

struct Grant {
  std::string identity;
  std::vector<std::string> publish;    ///< topic names, exact
  std::vector<std::string> subscribe;  ///< topic names, exact
};

/// Every identity of the scenario's swarm: agent<id> in file order, leader, monitor, operator.
std::vector<std::string> swarm_identities(const Scenario& s);

/// The grant of `identity` (one of swarm_identities(s)); throws std::invalid_argument for any other.
Grant grant_of(const Scenario& s, const std::string& identity);

/// The governance: on every domain, unauthenticated participants refused, join access control
/// on, discovery and liveliness encrypted, every topic's reads and writes access-controlled and
/// its payload encrypted.
std::string governance_xml();

/// A grant as a permissions document, valid from `not_before` to `not_after` (UTC,
/// "YYYY-MM-DDThh:mm:ss") on every domain; DENY by default.
std::string permissions_xml(const Grant& g, const std::string& not_before, const std::string& not_after);

/// A Fast DDS XML profile (its participant profile the default one) that gives any Fast DDS
/// application the identity `identity` of the credentials directory `dir`: how a third-party
/// subscriber joins a secured swarm (FASTRTPS_DEFAULT_PROFILES_FILE=DIR/<identity>/fastdds_profile.xml).
std::string fastdds_profile_xml(const std::string& dir, const std::string& identity);

}  // namespace bsw::dds
