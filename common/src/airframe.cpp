#include "bsw/airframe.hpp"

#include <stdexcept>

#include <Eigen/LU>

namespace bsw {

const char* to_string(Dynamics d) {
  switch (d) {
    case Dynamics::double_integrator: return "double_integrator";
  }
  return "?";
}

std::optional<Dynamics> parse_dynamics(const std::string& name) {
  if (name == "double_integrator") return Dynamics::double_integrator;
  return std::nullopt;
}

DoubleIntegratorAirframe::DoubleIntegratorAirframe(const AirframeParams& params)
    : J_(params.inertia), J_inv_(params.inertia.inverse()) {}

void DoubleIntegratorAirframe::hold(const RigidBodyState& x, const Command& u) {
  const auto* c = std::get_if<AccelerationTorque>(&u);
  if (c == nullptr) throw std::invalid_argument("double_integrator: takes an acceleration-and-torque command");
  accel_W_ = heading_of(x.q_WB) * c->accel_F;
  torque_B_ = c->torque_B;
}

void DoubleIntegratorAirframe::integrate(RigidBodyState& x, double dt_s) const {
  // The translational part is a double integrator under a constant acceleration; RK4 is exact
  // for it and is written out in closed form.
  x.p_W += dt_s * x.v_W + (0.5 * dt_s * dt_s) * accel_W_;
  x.v_W += dt_s * accel_W_;

  const auto f = [&](const Eigen::Vector4d& q, const Vec3& w, Eigen::Vector4d* dq, Vec3* dw) {
    *dq = quat_derivative_coeffs(Quat(q), w);
    *dw = J_inv_ * (torque_B_ - w.cross(J_ * w));
  };
  const Eigen::Vector4d q0 = x.q_WB.coeffs();
  const Vec3 w0 = x.omega_B;
  Eigen::Vector4d k1q, k2q, k3q, k4q;
  Vec3 k1w, k2w, k3w, k4w;
  f(q0, w0, &k1q, &k1w);
  f(q0 + 0.5 * dt_s * k1q, w0 + 0.5 * dt_s * k1w, &k2q, &k2w);
  f(q0 + 0.5 * dt_s * k2q, w0 + 0.5 * dt_s * k2w, &k3q, &k3w);
  f(q0 + dt_s * k3q, w0 + dt_s * k3w, &k4q, &k4w);
  const Eigen::Vector4d q1 = q0 + (dt_s / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
  x.omega_B = w0 + (dt_s / 6.0) * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
  x.q_WB = Quat(q1 / q1.norm());
}

std::unique_ptr<Airframe> make_airframe(Dynamics d, const AirframeParams& params) {
  switch (d) {
    case Dynamics::double_integrator: return std::make_unique<DoubleIntegratorAirframe>(params);
  }
  throw std::invalid_argument("make_airframe: unknown dynamics");
}

}  // namespace bsw
