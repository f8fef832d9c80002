// The one registry of the swarm's topics (wire format v1): each topic's name, its wire type, and
// the QoS profile (bearingswarm_qos.xml) of its writers and readers under each clock. Every
// process creates its endpoints through it (Participant::writer<Topic>, ::reader<Topic>), so no
// topic name or profile name is spelled anywhere else. docs/dds.md holds this table for readers;
// the test dds.registry checks it against those tables, the IDL and the QoS file.
#pragma once

#include <array>
#include <string>

#include "bearingswarm.h"
#include "bearingswarmPubSubTypes.h"

namespace bsw::dds {

namespace v1 = bearingswarm::v1;

enum class Topic { state, measurements, truth, status, reference, command, summary, actuators };

/// The run's clock, which decides the data topics' QoS: lockstep must lose nothing, real time
/// wants only the newest sample.
enum class Timing { lockstep, realtime };

/// Who holds an endpoint: a writer, a reader in the swarm's control loop, or the monitor's
/// reader, whose deeper history must not miss a logged sample.
enum class Endpoint { writer, reader, monitor };

/// For topics that belong to the swarm, not to one agent (command, summary).
inline constexpr int kSwarmWide = -1;

struct TopicSpec {
  Topic topic;
  const char* name;      ///< "{id}" stands for the agent's (or leader's) id
  const char* type;      ///< the IDL type's fully qualified name
  /// Profile names by [Endpoint][Timing].
  std::array<std::array<const char*, 2>, 3> profiles;
};

/// Every topic, in the order of enum Topic.
const std::array<TopicSpec, 8>& topic_registry();
const TopicSpec& spec(Topic t);

/// The topic's name for agent `id`; throws std::invalid_argument when `id` is kSwarmWide for a
/// per-agent topic, or an id for a swarm-wide one.
std::string topic_name(Topic t, int id);
/// The QoS profile of an endpoint of topic t under a clock.
const char* profile(Topic t, Timing timing, Endpoint e);

/// The wire type of each topic, at compile time.
template <Topic> struct Wire;
template <> struct Wire<Topic::state> { using type = v1::AgentState; using pubsub = v1::AgentStatePubSubType; };
template <> struct Wire<Topic::measurements> { using type = v1::Measurements; using pubsub = v1::MeasurementsPubSubType; };
template <> struct Wire<Topic::truth> { using type = v1::SimTruth; using pubsub = v1::SimTruthPubSubType; };
template <> struct Wire<Topic::status> { using type = v1::AgentStatus; using pubsub = v1::AgentStatusPubSubType; };
template <> struct Wire<Topic::reference> { using type = v1::LeaderReference; using pubsub = v1::LeaderReferencePubSubType; };
template <> struct Wire<Topic::command> { using type = v1::SwarmCommand; using pubsub = v1::SwarmCommandPubSubType; };
template <> struct Wire<Topic::summary> { using type = v1::MonitorSummary; using pubsub = v1::MonitorSummaryPubSubType; };
template <> struct Wire<Topic::actuators> { using type = v1::ActuatorReport; using pubsub = v1::ActuatorReportPubSubType; };
template <Topic K> using WireType = typename Wire<K>::type;

}  // namespace bsw::dds
