#include "convert.hpp"

#include <cmath>

namespace bsw::dds {

void fill(v1::Vec3& o, const Vec3& v) {
  o.x(v.x());
  o.y(v.y());
  o.z(v.z());
}
void fill(v1::Quat& o, const Quat& q) {
  o.qw(q.w());
  o.qx(q.x());
  o.qy(q.y());
  o.qz(q.z());
}
Vec3 from_idl(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }
Quat from_idl(const v1::Quat& q) { return {q.qw(), q.qx(), q.qy(), q.qz()}; }

void fill_truth(v1::SimTruth& t, int id, std::uint64_t step, double stamp, const RigidBodyState& x) {
  t.agent_id(static_cast<std::uint32_t>(id));
  t.step(step);
  t.stamp_s(stamp);
  fill(t.position_W(), x.p_W);
  fill(t.velocity_W(), x.v_W);
  fill(t.attitude_WB(), x.q_WB);
  fill(t.omega_B(), x.omega_B);
}

void fill_actuators(v1::ActuatorReport& o, int id, std::uint64_t step, double stamp, const ActuatorSample& a) {
  o.agent_id(static_cast<std::uint32_t>(id));
  o.step(step);
  o.stamp_s(stamp);
  fill(o.accel_demand_F(), a.accel_demand_F);
  fill(o.accel_limited_F(), a.accel_limited_F);
  o.thrust_demand_N(a.demand.thrust_N);
  o.thrust_N(a.applied.thrust_N);
  fill(o.torque_demand_B(), a.demand.torque_B);
  fill(o.torque_B(), a.applied.torque_B);
  o.tilt_rad(a.tilt_rad);
}

ActuatorSample from_actuators(const v1::ActuatorReport& r) {
  ActuatorSample a;
  a.accel_demand_F = from_idl(r.accel_demand_F());
  a.accel_limited_F = from_idl(r.accel_limited_F());
  a.demand.thrust_N = r.thrust_demand_N();
  a.applied.thrust_N = r.thrust_N();
  a.demand.torque_B = from_idl(r.torque_demand_B());
  a.applied.torque_B = from_idl(r.torque_B());
  a.tilt_rad = r.tilt_rad();
  return a;
}

RigidBodyState from_truth(const v1::SimTruth& t) {
  RigidBodyState x;
  x.p_W = from_idl(t.position_W());
  x.v_W = from_idl(t.velocity_W());
  x.q_WB = from_idl(t.attitude_WB());
  x.omega_B = from_idl(t.omega_B());
  return x;
}

void fill_state(v1::AgentState& s, int id, std::uint64_t step, double stamp, const RigidBodyState& x,
                const NeighborBroadcast& b, v1::LoopHealth health) {
  s.agent_id(static_cast<std::uint32_t>(id));
  s.step(step);
  s.stamp_s(stamp);
  fill(s.attitude_WB(), x.q_WB);
  fill(s.omega_B(), b.omega_B);
  fill(s.accel_B(), b.accel_B);
  s.health(health);
}

NeighborBroadcast from_state(const v1::AgentState& s) { return {from_idl(s.omega_B()), from_idl(s.accel_B())}; }

void fill_reference(v1::LeaderReference& o, int id, std::uint64_t step, double stamp, const LeaderReference& r,
                    double scale, std::uint32_t phase) {
  o.leader_id(static_cast<std::uint32_t>(id));
  o.step(step);
  o.stamp_s(stamp);
  fill(o.position_W(), r.p_W);
  fill(o.velocity_W(), r.v_W);
  fill(o.accel_W(), r.a_W);
  fill(o.attitude_WD(), r.q_WD);
  fill(o.omega_D(), r.omega_D);
  fill(o.domega_D(), r.domega_D);
  o.scale(scale);
  o.phase_index(phase);
}

LeaderReference from_reference(const v1::LeaderReference& r) {
  LeaderReference o;
  o.p_W = from_idl(r.position_W());
  o.v_W = from_idl(r.velocity_W());
  o.a_W = from_idl(r.accel_W());
  o.q_WD = from_idl(r.attitude_WD());
  o.omega_D = from_idl(r.omega_D());
  o.domega_D = from_idl(r.domega_D());
  return o;
}

void fill_measurement(v1::NeighborMeasurement& m, int neighbor_id, const NeighborInput& in) {
  m.neighbor_id(static_cast<std::uint32_t>(neighbor_id));
  m.valid(in.valid);
  fill(m.bearing_B(), in.meas.bearing_B);
  m.range_m(in.meas.range_m);
  fill(m.rel_velocity_B(), in.meas.rel_velocity_B);
  fill(m.relative_attitude(), in.meas.q_ij);
}

v1::LoopHealth to_idl(LoopHealth h) {
  switch (h) {
    case LoopHealth::ok: return v1::HEALTH_OK;
    case LoopHealth::degraded: return v1::HEALTH_DEGRADED;
    case LoopHealth::hold: return v1::HEALTH_HOLD;
    case LoopHealth::landed: return v1::HEALTH_LANDED;
    case LoopHealth::stopped: return v1::HEALTH_STOPPED;
  }
  return v1::HEALTH_OK;
}

OperatorCommand from_idl(v1::CommandKind k) {
  switch (k) {
    case v1::COMMAND_RESUME: return OperatorCommand::resume;
    case v1::COMMAND_HOLD: return OperatorCommand::hold;
    case v1::COMMAND_LAND: return OperatorCommand::land;
  }
  return OperatorCommand::hold;  // an unknown kind: the safe one
}

v1::CommandKind to_idl(OperatorCommand c) {
  switch (c) {
    case OperatorCommand::resume: return v1::COMMAND_RESUME;
    case OperatorCommand::hold: return v1::COMMAND_HOLD;
    case OperatorCommand::land: return v1::COMMAND_LAND;
  }
  return v1::COMMAND_HOLD;
}

namespace {
bool defined(v1::LoopHealth h) { return static_cast<std::uint32_t>(h) <= static_cast<std::uint32_t>(v1::HEALTH_STOPPED); }
}  // namespace

std::optional<Reject> check_state(const v1::AgentState& s, const NeighborBroadcast& b) {
  const Quat q = from_idl(s.attitude_WB());
  if (!q.coeffs().allFinite()) return Reject::non_finite;
  if (const auto r = check_value(b)) return r;
  if (!is_unit(q)) return Reject::non_unit_quaternion;
  if (!defined(s.health())) return Reject::invalid_value;
  return std::nullopt;
}

std::optional<Reject> check_status(const v1::AgentStatus& s) {
  if (!std::isfinite(s.loop_rate_hz()) || !std::isfinite(s.max_data_age_s())) return Reject::non_finite;
  if (!defined(s.health())) return Reject::invalid_value;
  return std::nullopt;
}

std::optional<Reject> check_command(const v1::SwarmCommand& c) {
  if (static_cast<std::uint32_t>(c.kind()) > static_cast<std::uint32_t>(v1::COMMAND_LAND)) return Reject::invalid_value;
  return std::nullopt;
}

}  // namespace bsw::dds
