#include "dds/topics.hpp"

#include <stdexcept>

namespace bsw::dds {

namespace {

// [Endpoint][Timing]: {writer}, {reader}, {monitor}, each {lockstep, realtime}.
constexpr std::array<std::array<const char*, 2>, 3> kData{{
    {"bsw.lockstep", "bsw.realtime"}, {"bsw.lockstep", "bsw.realtime"}, {"bsw.monitor.lockstep", "bsw.monitor.realtime"}}};
constexpr std::array<std::array<const char*, 2>, 3> kReference{{
    {"bsw.lockstep", "bsw.reference"}, {"bsw.lockstep", "bsw.reference"}, {"bsw.monitor.lockstep", "bsw.reference"}}};
constexpr std::array<std::array<const char*, 2>, 3> kStatus{{
    {"bsw.status", "bsw.status"}, {"bsw.status", "bsw.status"}, {"bsw.status", "bsw.status"}}};
constexpr std::array<std::array<const char*, 2>, 3> kCommand{{
    {"bsw.command", "bsw.command"}, {"bsw.command", "bsw.command"}, {"bsw.command", "bsw.command"}}};
constexpr std::array<std::array<const char*, 2>, 3> kSummary{{
    {"bsw.summary", "bsw.summary"}, {"bsw.summary", "bsw.summary"}, {"bsw.summary", "bsw.summary"}}};

const std::array<TopicSpec, 8> kTopics{{
    {Topic::state, "bsw/v1/agent/{id}/state", "bearingswarm::v1::AgentState", kData},
    {Topic::measurements, "bsw/v1/agent/{id}/measurements", "bearingswarm::v1::Measurements", kData},
    {Topic::truth, "bsw/v1/sim/agent/{id}/truth", "bearingswarm::v1::SimTruth", kData},
    {Topic::status, "bsw/v1/agent/{id}/status", "bearingswarm::v1::AgentStatus", kStatus},
    {Topic::reference, "bsw/v1/leader/{id}/reference", "bearingswarm::v1::LeaderReference", kReference},
    {Topic::command, "bsw/v1/swarm/command", "bearingswarm::v1::SwarmCommand", kCommand},
    {Topic::summary, "bsw/v1/monitor/summary", "bearingswarm::v1::MonitorSummary", kSummary},
    {Topic::actuators, "bsw/v1/agent/{id}/actuators", "bearingswarm::v1::ActuatorReport", kData},
}};

}  // namespace

const std::array<TopicSpec, 8>& topic_registry() { return kTopics; }

const TopicSpec& spec(Topic t) { return kTopics[static_cast<std::size_t>(t)]; }

std::string topic_name(Topic t, int id) {
  std::string name = spec(t).name;
  const auto at = name.find("{id}");
  if ((at == std::string::npos) != (id == kSwarmWide)) {
    throw std::invalid_argument(name + (id == kSwarmWide ? ": needs an agent id" : ": is swarm-wide, it takes no agent id"));
  }
  if (at != std::string::npos) name.replace(at, 4, std::to_string(id));
  return name;
}

const char* profile(Topic t, Timing timing, Endpoint e) {
  return spec(t).profiles[static_cast<std::size_t>(e)][static_cast<std::size_t>(timing)];
}

}  // namespace bsw::dds
