#include "bsw/agent_runtime.hpp"

#include <algorithm>
#include <cmath>

#include "bsw/airframe_record.hpp"

namespace bsw {

AgentRuntime::AgentRuntime(const Scenario& s, int index, const RigidBodyState& initial)
    : params_(controller_params(s, index)),
      dynamics_(s.dynamics),
      airframe_params_(s.agents[static_cast<size_t>(index)].airframe),
      airframe_(make_airframe(dynamics_, airframe_params_)),
      gyro_(s.gyro, sensor_seed(s.seed, s.agents[static_cast<size_t>(index)].id, -1)),
      h_(1.0 / s.rates.control_hz),
      dt_integration_(1.0 / s.rates.integration_hz),
      substeps_(s.rates.substeps()),
      x_(initial),
      coast_steps_(std::llround(kCoastLimit_s * s.rates.control_hz)) {
  for (const auto& nb : s.graph.neighbors(index)) neighbors_.push_back(nb.index);
  // Each link draws its faults from its own seed: the scenario's and the two agents' ids, so
  // that the in-process simulator and the agent processes lose the same samples.
  const int own_id = s.agents[static_cast<size_t>(index)].id;
  links_.reserve(neighbors_.size());
  for (const int j : neighbors_) {
    const int sender = s.agents[static_cast<size_t>(j)].id;
    links_.emplace_back(link_params(s, own_id, sender), link_seed(s.seed, own_id, sender));
    sensors_.emplace_back(s.sensor, sensor_seed(s.seed, own_id, sender));
  }
  inputs_.resize(neighbors_.size());
  if (params_.sync.accel_feedforward != 0.0 && params_.role == Role::follower) rates_.resize(neighbors_.size());
  omega_read_ = gyro_.read(x_.omega_B);
}

// The hot loop of every run: the links, the sensor and the controller are inlined into it
// (flatten), so that the seams cost nothing on the exact path.
#if defined(__GNUC__)
__attribute__((flatten))
#endif
void AgentRuntime::step(std::int64_t k, const LeaderReference* reference) {
  if (dynamics_ == Dynamics::quadrotor) tilt_ = tilt_of(x_.q_WB);
  for (size_t n = 0; n < neighbors_.size(); ++n) {
    NeighborInput& in = inputs_[n];
    const std::optional<Link::Use> got = links_[n].use(k);
    in.valid = got.has_value();
    if (!in.valid) continue;
    const std::optional<RelativeMeasurement> m =
        sensors_[n].measure(k, x_, *got->truth.value, static_cast<double>(k - got->truth.step) * h_);
    in.valid = m.has_value();
    if (!in.valid) continue;
    in.meas = *m;
    in.msg = *got->msg.value;
    if (!rates_.empty()) rates_[n].update(got->msg.step, in.msg.omega_B, h_, &in);
  }
  ControllerInputs ci;
  ci.own = {x_.q_WB, omega_read_, x_.v_W};
  if (params_.formation.rotating_frame) {
    ci.own.heading_rate = heading_rate(x_.q_WB, omega_read_);
    ci.own.heading_accel = out_.heading_accel;  // what its last command asked
  }
  ci.neighbors = &inputs_;
  LeaderNavigation nav{x_.p_W, x_.v_W};
  if (params_.role == Role::leader) {
    ci.reference = reference;
    ci.navigation = &nav;
  }
  ci.hold = holding_ >= coast_steps_ ? HoldMode::safe : HoldMode::coast;
  out_ = bsw::step(params_, ci);
  holding_ = out_.status == StepStatus::hold ? holding_ + 1 : 0;
  airframe_->hold(x_, out_.command);
  for (int i = 0; i < substeps_; ++i) airframe_->integrate(x_, dt_integration_);
  omega_read_ = gyro_.read(x_.omega_B);
}

void edge_errors(const Scenario& s, const std::vector<RigidBodyState>& x, const Quat& q_WD,
                 std::vector<EdgeError>* out) {
  const auto& edges = s.graph.edges();
  out->resize(edges.size());
  for (size_t e = 0; e < edges.size(); ++e) {
    const RigidBodyState& xi = x[static_cast<size_t>(edges[e].i)];
    const RigidBodyState& xj = x[static_cast<size_t>(edges[e].j)];
    (*out)[e].bearing = (bearing(xi.p_W, xj.p_W) - q_WD * s.edge_bearings_F[e]).norm();
    (*out)[e].attitude = relative_attitude(xi.q_WB, xj.q_WB).vec().norm();
  }
}

double tilt_of(const Quat& q_WB) { return std::acos(std::clamp((q_WB * Vec3::UnitZ()).z(), -1.0, 1.0)); }

std::optional<ActuatorSample> AgentRuntime::actuators() const {
  if (airframe_->kind() != Dynamics::quadrotor) return std::nullopt;
  ActuatorSample a;
  a.accel_demand_F = out_.accel_demand_F;
  a.accel_limited_F = out_.accel_limited_F;
  if (const auto* c = std::get_if<ThrustTorque>(&out_.command)) a.demand = *c;
  a.applied = static_cast<const QuadrotorAirframe&>(*airframe_).applied();
  a.tilt_rad = tilt_;
  return a;
}

void AgentRuntime::NeighborRates::update(std::int64_t step, const Vec3& omega_B, double h, NeighborInput* in) {
  if (step != step_) {
    if (step_ >= 0 && step > step_) {
      omega_dot_B_ = (omega_B - omega_B_) / (static_cast<double>(step - step_) * h);
      has_ = true;
    }
    step_ = step;
    omega_B_ = omega_B;
  }
  in->omega_dot_B = omega_dot_B_;
  in->has_omega_dot = has_;
}

void AgentRuntime::take_off_again() {
  x_ = replacement_state(x_);
  airframe_ = make_airframe(dynamics_, airframe_params_);
  for (Sensor& s : sensors_) s.reset();
  omega_read_ = gyro_.read(x_.omega_B);
  out_ = ControllerOutput{};
  holding_ = 0;
  for (NeighborRates& r : rates_) r = NeighborRates{};
}

}  // namespace bsw
