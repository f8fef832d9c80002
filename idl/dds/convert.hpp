// IDL <-> Eigen/core translations at the executables' edges. Doubles travel unchanged, so a value
// that crosses DDS is bit-identical on the other side.
//
// The fill_* functions write into an existing sample: the generated types' constructors register
// every TypeObject again (fastddsgen 2.3), which costs milliseconds, so hot loops keep one sample
// per topic and refill it.
#pragma once

#include <optional>

#include "bearingswarm.h"
#include "bsw/agent_loop.hpp"
#include "bsw/agent_runtime.hpp"
#include "bsw/control.hpp"
#include "bsw/reference.hpp"
#include "bsw/airframe.hpp"
#include "bsw/sample_check.hpp"

namespace bsw::dds {

namespace v1 = bearingswarm::v1;

void fill(v1::Vec3& o, const Vec3& v);
void fill(v1::Quat& o, const Quat& q);
Vec3 from_idl(const v1::Vec3& v);
Quat from_idl(const v1::Quat& q);

void fill_truth(v1::SimTruth& t, int id, std::uint64_t step, double stamp, const RigidBodyState& x);
RigidBodyState from_truth(const v1::SimTruth& t);

void fill_state(v1::AgentState& s, int id, std::uint64_t step, double stamp, const RigidBodyState& x,
                const NeighborBroadcast& b, v1::LoopHealth health);
NeighborBroadcast from_state(const v1::AgentState& s);

void fill_reference(v1::LeaderReference& o, int id, std::uint64_t step, double stamp, const LeaderReference& r,
                    double scale, std::uint32_t phase);
LeaderReference from_reference(const v1::LeaderReference& r);

void fill_measurement(v1::NeighborMeasurement& m, int neighbor_id, const NeighborInput& in);

void fill_actuators(v1::ActuatorReport& o, int id, std::uint64_t step, double stamp, const ActuatorSample& a);
ActuatorSample from_actuators(const v1::ActuatorReport& r);

v1::LoopHealth to_idl(LoopHealth h);
OperatorCommand from_idl(v1::CommandKind k);
v1::CommandKind to_idl(OperatorCommand c);

/// The value checks of the wire types that carry more than core types (bsw/sample_check.hpp):
/// an AgentState's attitude (finite, unit), its broadcast b (finite) and its health (defined);
/// an AgentStatus's numbers (finite) and health; a SwarmCommand's kind (defined). A value
/// outside what wire version v1 defines is Reject::invalid_value.
std::optional<Reject> check_state(const v1::AgentState& s, const NeighborBroadcast& b);
std::optional<Reject> check_status(const v1::AgentStatus& s);
std::optional<Reject> check_command(const v1::SwarmCommand& c);

}  // namespace bsw::dds
