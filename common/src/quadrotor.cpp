#include "bsw/quadrotor.hpp"

#include <algorithm>
#include <cmath>

namespace bsw {

namespace {
// The smallest upward thrust the cascade asks for, as a fraction of the hover thrust m g: a
// demand to fall faster than gravity keeps the thrust axis defined (pointing up) instead.
constexpr double kMinUpFraction = 1e-2;
}  // namespace

Vec3 limited_thrust_vector_F(const QuadrotorParams& p, double mass_kg, const Vec3& u_F) {
  const double hover = mass_kg * kGravity;
  if (!u_F.allFinite()) return {0.0, 0.0, -hover};
  const Vec3 f = mass_kg * (u_F - kGravity * Vec3::UnitZ());
  // The vertical part first (z down: up is -f_z), within the thrust range.
  const double up_lo = std::max(p.thrust_min_N, kMinUpFraction * hover);
  const double up = std::clamp(-f.z(), up_lo, std::max(up_lo, p.thrust_max_N));
  // Then the horizontal part, within the tilt limit and what thrust_max leaves.
  const double room = std::sqrt(std::max(0.0, p.thrust_max_N * p.thrust_max_N - up * up));
  const double h_max = std::min(up * std::tan(p.tilt_max_rad), room);
  Eigen::Vector2d h(f.x(), f.y());
  const double hn = h.norm();
  if (hn > h_max) h *= h_max / hn;
  return {h.x(), h.y(), -up};
}

Vec3 tilt_error_B(const Vec3& b3d_B) {
  // e3 x b3d and the angle between them.
  const Vec3 axis(-b3d_B.y(), b3d_B.x(), 0.0);
  const double s = axis.norm();
  const double angle = std::atan2(s, b3d_B.z());
  if (s < 1e-12) return b3d_B.z() >= 0.0 ? Vec3::Zero() : Vec3(kPi, 0.0, 0.0);
  return (angle / s) * axis;
}

double heading_rate(const Quat& q, const Vec3& omega_B) {
  // psi = 2 atan2(z, w) (the twist of q about z), so psi_dot = 2 (w z_dot - z w_dot) / (w^2 + z^2).
  const Eigen::Vector4d dq = quat_derivative_coeffs(q, omega_B);  // x, y, z, w
  const double n2 = q.w() * q.w() + q.z() * q.z();
  if (n2 < 1e-12) return 0.0;
  return 2.0 * (q.w() * dq(2) - q.z() * dq(3)) / n2;
}

double heading_error(const Quat& q_a, const Quat& q_b) {
  return canonical(heading_of(q_b).conjugate() * heading_of(q_a)).z();
}

ThrustTorque cascade(const QuadrotorParams& p, const Mat3& inertia, const Quat& q_FB, const Vec3& omega_B,
                     const Vec3& f_F, double psi_ddot, Vec3* omega_dot_B) {
  const Mat3 R_FB = q_FB.toRotationMatrix();
  const Vec3 b3_F = R_FB.col(2);
  ThrustTorque c;
  c.thrust_N = std::max(0.0, -f_F.dot(b3_F));  // Gamma = f . (-b3)
  const Vec3 b3d_B = R_FB.transpose() * (-f_F.normalized());
  Vec3 rate_sp = p.k_att * tilt_error_B(b3d_B);
  const double n = rate_sp.norm();
  if (n > p.body_rate_max_rad_s) rate_sp *= p.body_rate_max_rad_s / n;
  Vec3 wd;
  wd.x() = p.k_rate * (rate_sp.x() - omega_B.x());
  wd.y() = p.k_rate * (rate_sp.y() - omega_B.y());
  // The heading's acceleration about b3; at the rate limit it may only slow the turn.
  const double r = omega_B.z(), r_max = p.body_rate_max_rad_s;
  wd.z() = psi_ddot;
  if ((r >= r_max && wd.z() > 0.0) || (r <= -r_max && wd.z() < 0.0)) wd.z() = p.k_rate * (std::clamp(r, -r_max, r_max) - r);
  c.torque_B = omega_B.cross(inertia * omega_B) + inertia * wd;
  if (omega_dot_B != nullptr) *omega_dot_B = wd;
  return c;
}

ThrustTorque clip(const QuadrotorParams& p, const ThrustTorque& d) {
  ThrustTorque c;
  // NaN (never produced by the cascade for finite inputs) gives the least: minimum thrust, no torque.
  c.thrust_N = std::isnan(d.thrust_N) ? p.thrust_min_N : std::clamp(d.thrust_N, p.thrust_min_N, p.thrust_max_N);
  for (int k = 0; k < 3; ++k) {
    const double t = d.torque_B(k);
    c.torque_B(k) = std::isnan(t) ? 0.0 : std::clamp(t, -p.torque_max_Nm(k), p.torque_max_Nm(k));
  }
  return c;
}

}  // namespace bsw
