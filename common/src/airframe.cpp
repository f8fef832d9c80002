#include "bsw/airframe.hpp"

#include <stdexcept>
#include <type_traits>

#include <Eigen/LU>

namespace bsw {

const char* to_string(Dynamics d) {
  switch (d) {
    case Dynamics::double_integrator: return "double_integrator";
    case Dynamics::quadrotor: return "quadrotor";
  }
  return "?";
}

std::optional<Dynamics> parse_dynamics(const std::string& name) {
  if (name == "double_integrator") return Dynamics::double_integrator;
  if (name == "quadrotor") return Dynamics::quadrotor;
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

void DoubleIntegratorAirframe::integrate(RigidBodyState& x, double dt_s) {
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

QuadrotorAirframe::QuadrotorAirframe(const AirframeParams& params)
    : p_(params), J_inv_(params.inertia.inverse()) {
  actual_.thrust_N = p_.mass_kg * kGravity;
  applied_ = actual_;
}

void QuadrotorAirframe::hold(const RigidBodyState& x, const Command& u) {
  const auto* c = std::get_if<ThrustTorque>(&u);
  if (c == nullptr) throw std::invalid_argument("quadrotor: takes a thrust-and-torque command");
  applied_ = clip(p_.quadrotor, *c);
  if (p_.quadrotor.motor_time_constant_s <= 0.0) actual_ = applied_;
  v_hold_ = v_now_ = x.v_W;
  elapsed_s_ = 0.0;
}

Vec3 QuadrotorAirframe::achieved_accel_W() const {
  return elapsed_s_ > 0.0 ? Vec3((v_now_ - v_hold_) / elapsed_s_) : Vec3::Zero();
}

namespace {
// The state of (6) with the rotors' actual thrust and torque, for RK4.
struct QuadState {
  Vec3 p, v;
  Eigen::Vector4d q;  // x, y, z, w
  Vec3 w;
  double thrust;
  Vec3 torque;
};
QuadState axpy(const QuadState& a, double h, const QuadState& d) {
  return {a.p + h * d.p, a.v + h * d.v, a.q + h * d.q, a.w + h * d.w, a.thrust + h * d.thrust, a.torque + h * d.torque};
}
}  // namespace

void QuadrotorAirframe::integrate(RigidBodyState& x, double dt_s) {
  const double m = p_.mass_kg;
  const Mat3& J = p_.inertia;
  const double tau_m = p_.quadrotor.motor_time_constant_s;
  const auto f = [&](const QuadState& s) {
    QuadState d;
    const double qx = s.q(0), qy = s.q(1), qz = s.q(2), qw = s.q(3);
    const double n2 = s.q.squaredNorm();
    // b3 = R_WB e3 of the normalised quaternion.
    const Vec3 b3 = Vec3(2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), qw * qw - qx * qx - qy * qy + qz * qz) / n2;
    d.p = s.v;
    d.v = kGravity * Vec3::UnitZ() - (s.thrust / m) * b3;  // (6)
    d.q = quat_derivative_coeffs(Quat(s.q), s.w);
    d.w = J_inv_ * (s.torque - s.w.cross(J * s.w));
    if (tau_m > 0.0) {
      d.thrust = (applied_.thrust_N - s.thrust) / tau_m;
      d.torque = (applied_.torque_B - s.torque) / tau_m;
    } else {
      d.thrust = 0.0;
      d.torque = Vec3::Zero();
    }
    return d;
  };
  const QuadState s0{x.p_W, x.v_W, x.q_WB.coeffs(), x.omega_B, actual_.thrust_N, actual_.torque_B};
  const QuadState k1 = f(s0);
  const QuadState k2 = f(axpy(s0, 0.5 * dt_s, k1));
  const QuadState k3 = f(axpy(s0, 0.5 * dt_s, k2));
  const QuadState k4 = f(axpy(s0, dt_s, k3));
  const auto combine = [&](auto m_) -> std::decay_t<decltype(s0.*m_)> {
    return s0.*m_ + (dt_s / 6.0) * (k1.*m_ + 2.0 * k2.*m_ + 2.0 * k3.*m_ + k4.*m_);
  };
  x.p_W = combine(&QuadState::p);
  x.v_W = combine(&QuadState::v);
  const Eigen::Vector4d q1 = combine(&QuadState::q);
  x.q_WB = Quat(q1 / q1.norm());
  x.omega_B = combine(&QuadState::w);
  if (tau_m > 0.0) {
    actual_.thrust_N = combine(&QuadState::thrust);
    actual_.torque_B = combine(&QuadState::torque);
  }
  v_now_ = x.v_W;
  elapsed_s_ += dt_s;
}

std::unique_ptr<Airframe> make_airframe(Dynamics d, const AirframeParams& params) {
  switch (d) {
    case Dynamics::double_integrator: return std::make_unique<DoubleIntegratorAirframe>(params);
    case Dynamics::quadrotor: return std::make_unique<QuadrotorAirframe>(params);
  }
  throw std::invalid_argument("make_airframe: unknown dynamics");
}

}  // namespace bsw
