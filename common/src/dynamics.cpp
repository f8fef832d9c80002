#include "bsw/dynamics.hpp"

#include <Eigen/LU>

namespace bsw {

PaperModel::PaperModel(const AirframeParams& airframe)
    : J_(airframe.inertia), J_inv_(airframe.inertia.inverse()) {}

HeldCommand PaperModel::hold(const RigidBodyState& x, const ControllerOutput& u) const {
  return {heading_of(x.q_WB) * u.accel_F, u.torque_B};
}

namespace {
struct Deriv {
  Vec3 dp, dv;
  Eigen::Vector4d dq;  // Eigen coefficient order x, y, z, w
  Vec3 dw;
};
}  // namespace

void PaperModel::integrate(RigidBodyState& x, const HeldCommand& u, double dt_s) const {
  // The translational part is a double integrator under a constant acceleration; RK4 is exact
  // for it and is written out in closed form.
  x.p_W += dt_s * x.v_W + (0.5 * dt_s * dt_s) * u.accel_W;
  x.v_W += dt_s * u.accel_W;

  const auto f = [&](const Eigen::Vector4d& q, const Vec3& w, Eigen::Vector4d* dq, Vec3* dw) {
    *dq = quat_derivative_coeffs(Quat(q), w);
    *dw = J_inv_ * (u.torque_B - w.cross(J_ * w));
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

RelativeMeasurement sense(const RigidBodyState& self, const RigidBodyState& other) {
  RelativeMeasurement m;
  const Quat q_BW = self.q_WB.conjugate();
  const Vec3 e_W = other.p_W - self.p_W;
  m.range_m = e_W.norm();
  m.bearing_B = q_BW * (e_W / m.range_m);
  m.rel_velocity_B = q_BW * (other.v_W - self.v_W);
  m.q_ij = relative_attitude(self.q_WB, other.q_WB);
  return m;
}

RigidBodyState extrapolate(const RigidBodyState& x, double dt_s) {
  RigidBodyState y = x;
  y.p_W += dt_s * x.v_W;
  const double angle = x.omega_B.norm() * dt_s;
  if (angle != 0.0) y.q_WB = (x.q_WB * Quat(Eigen::AngleAxisd(angle, x.omega_B.normalized()))).normalized();
  return y;
}

NeighborBroadcast make_broadcast(const RigidBodyState& x, const HeldCommand& last) {
  return {x.omega_B, x.q_WB.conjugate() * last.accel_W};
}

}  // namespace bsw
