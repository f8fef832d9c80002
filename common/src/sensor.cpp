#include "bsw/sensor.hpp"

#include <algorithm>
#include <cmath>

namespace bsw {

RigidBodyState extrapolate(const RigidBodyState& x, double dt_s) {
  RigidBodyState y = x;
  y.p_W += dt_s * x.v_W;
  const double angle = x.omega_B.norm() * dt_s;
  if (angle != 0.0) y.q_WB = (x.q_WB * Quat(Eigen::AngleAxisd(angle, x.omega_B.normalized()))).normalized();
  return y;
}

std::uint64_t sensor_seed(std::uint64_t scenario_seed, int receiver_id, int sender_id) {
  SplitMix64 g(scenario_seed, 0x53454E5300000000ULL ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(receiver_id)) << 32) ^
                                  static_cast<std::uint32_t>(sender_id));
  return g.next();
}

namespace {
Vec3 normal3(SplitMix64& r) {
  const double x = r.normal();
  const double y = r.normal();
  const double z = r.normal();
  return {x, y, z};
}
// exp of a small rotation vector.
Quat exp_small(const Vec3& phi) {
  const double a = phi.norm();
  if (a == 0.0) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(a, phi / a));
}
}  // namespace

RelativeMeasurement Sensor::noisy(const RelativeMeasurement& t) {
  RelativeMeasurement m = t;
  if (p_.bearing_sigma_rad > 0.0) {
    // Two axes perpendicular to the bearing, and a rotation about them.
    const Vec3 g = t.bearing_B;
    const Vec3 e1 = (std::abs(g.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(g).normalized();
    const Vec3 e2 = g.cross(e1);
    const double a = p_.bearing_sigma_rad * rng_.normal();
    const double b = p_.bearing_sigma_rad * rng_.normal();
    m.bearing_B = (exp_small(a * e1 + b * e2) * g).normalized();
  }
  if (p_.range_sigma_m > 0.0) m.range_m = std::max(1e-3, t.range_m + p_.range_sigma_m * rng_.normal());
  if (p_.velocity_sigma_m_s > 0.0) m.rel_velocity_B = t.rel_velocity_B + p_.velocity_sigma_m_s * normal3(rng_);
  if (p_.attitude_sigma_rad > 0.0) m.q_ij = canonical((t.q_ij * exp_small(p_.attitude_sigma_rad * normal3(rng_))).normalized());
  return m;
}

std::optional<RelativeMeasurement> Sensor::model(std::int64_t k, const RelativeMeasurement& truth) {
  const std::int64_t period = p_.period_steps;
  if (k % period == 0) {
    // A capture: lost with the dropout's probability, else noisy (a lost one takes one draw).
    const bool lost = p_.dropout > 0.0 && rng_.uniform01() < p_.dropout;
    captures_.push_back({k, lost, lost ? truth : noisy(truth)});
  }
  // The newest capture old enough to be delivered; older ones are no longer needed.
  const std::int64_t due = k - p_.latency_periods;
  while (captures_.size() > 1 && captures_[1].k <= due) captures_.pop_front();
  if (captures_.empty() || captures_.front().k > due) return std::nullopt;
  const Capture& c = captures_.front();
  // Held until the next capture is due; a lost one, or one its link did not bring, leaves a gap.
  if (c.lost || due - c.k >= period) return std::nullopt;
  // The field of view: the angle between body +x and the bearing.
  if (p_.field_of_view_rad < 2.0 * kPi &&
      std::acos(std::clamp(c.m.bearing_B.x(), -1.0, 1.0)) > 0.5 * p_.field_of_view_rad) {
    return std::nullopt;
  }
  return c.m;
}

Gyro::Gyro(const GyroParams& p, std::uint64_t seed) : p_(p), rng_(seed), exact_(p.exact()) {
  if (p_.bias_sigma_rad_s > 0.0) bias_ = p_.bias_sigma_rad_s * normal3(rng_);
}

}  // namespace bsw
