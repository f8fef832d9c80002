// The sensors: how one agent measures a neighbour, and its own body rate. Composed into
// AgentRuntime, the same objects in the in-process simulator and in the agent process, so that
// a seeded run is the same in both. One Sensor per neighbour (its own random stream, seeded by the
// scenario's seed and the two ids, as the links are), one Gyro per agent.
//
// Every model is off by default: then the measurement is exact and takes no random draw, the
// paper's reproduction. The models (scenario `sensor:`; scenarios/README.md):
//   bearing     the unit bearing turned by a random small angle: a Gaussian of sigma per axis
//               perpendicular to it (a camera's angular noise);
//   field of view  a neighbour whose bearing is more than half the field of view away from the
//               body x axis is not seen (360 degrees: all round);
//   range, relative velocity   additive Gaussian noise (per component for the velocity);
//   relative attitude          Q_ij turned by a small random rotation, Gaussian per axis;
//   rate        a capture every `period_steps` control steps; between captures the last one is held;
//   latency     a capture is usable `latency_periods` control steps after it was made;
//   dropout     each capture is lost with this probability: the neighbour is missing until the
//               next capture is due (StepStatus::degraded, as for a lost sample);
//   gyro        the own body rate as the controller and the broadcast see it: white Gaussian noise
//               per axis and step, plus a constant bias per axis drawn once per agent.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"
#include "bsw/rng.hpp"

namespace bsw {

/// Agent i's exact measurement of neighbour j from both true states: bearing, range, relative
/// velocity and relative attitude, expressed in B_i.
inline RelativeMeasurement sense(const RigidBodyState& self, const RigidBodyState& other) {
  RelativeMeasurement m;
  const Quat q_BW = self.q_WB.conjugate();
  const Vec3 e_W = other.p_W - self.p_W;
  m.range_m = e_W.norm();
  m.bearing_B = q_BW * (e_W / m.range_m);
  m.rel_velocity_B = q_BW * (other.v_W - self.v_W);
  m.q_ij = relative_attitude(self.q_WB, other.q_WB);
  return m;
}

/// The state dt_s later under constant velocity and body rate (first order).
RigidBodyState extrapolate(const RigidBodyState& x, double dt_s);

/// A neighbour sensor's model. Every default is the exact sensor.
struct SensorParams {
  double bearing_sigma_rad = 0.0;      ///< angular noise of the bearing, per perpendicular axis [rad]
  double field_of_view_rad = 2.0 * kPi;  ///< full cone angle about body +x [rad]
  double range_sigma_m = 0.0;          ///< [m]
  double velocity_sigma_m_s = 0.0;     ///< per component [m/s]
  double attitude_sigma_rad = 0.0;     ///< rotation noise of Q_ij, per axis [rad]
  int period_steps = 1;                ///< control steps between captures (control_hz / rate_hz)
  int latency_periods = 0;             ///< control steps from capture to use
  double dropout = 0.0;                ///< probability that a capture is lost, in [0, 1)
  bool exact() const {
    return bearing_sigma_rad == 0.0 && field_of_view_rad >= 2.0 * kPi && range_sigma_m == 0.0 &&
           velocity_sigma_m_s == 0.0 && attitude_sigma_rad == 0.0 && period_steps == 1 && latency_periods == 0 &&
           dropout == 0.0;
  }
};

struct GyroParams {
  double sigma_rad_s = 0.0;       ///< white noise per axis and control step [rad/s]
  double bias_sigma_rad_s = 0.0;  ///< each agent's constant bias per axis is drawn from N(0, this) [rad/s]
  bool exact() const { return sigma_rad_s == 0.0 && bias_sigma_rad_s == 0.0; }
};

/// The seed of agent receiver_id's sensor of sender_id (or, with sender_id = -1, of its gyro).
std::uint64_t sensor_seed(std::uint64_t scenario_seed, int receiver_id, int sender_id);

/// One agent's sensor of one neighbour.
class Sensor {
 public:
  explicit Sensor(const SensorParams& p = {}, std::uint64_t seed = 0) : p_(p), rng_(seed), exact_(p.exact()) {}
  const SensorParams& params() const { return p_; }

  /// What step k may use of the neighbour, measured from i's true state and the neighbour's truth
  /// as it was age_s ago (the newest its link delivered; 0 in lockstep and in-process; a real
  /// sensor measures the present, so the neighbour is first carried forward by age_s). Nothing
  /// when the neighbour is not seen: outside the field of view, its capture lost, or no capture
  /// usable yet. The exact sensor returns sense() itself.
  std::optional<RelativeMeasurement> measure(std::int64_t k, const RigidBodyState& self, const RigidBodyState& other,
                                             double age_s) {
    const RelativeMeasurement m = age_s > 0.0 ? sense(self, extrapolate(other, age_s)) : sense(self, other);
    if (exact_) return m;
    return model(k, m);
  }
  /// The sensor starts afresh (a replacement airframe): no capture held.
  void reset() { captures_.clear(); }

 private:
  struct Capture {
    std::int64_t k;
    bool lost;
    RelativeMeasurement m;
  };
  std::optional<RelativeMeasurement> model(std::int64_t k, const RelativeMeasurement& truth);
  RelativeMeasurement noisy(const RelativeMeasurement& truth);

  SensorParams p_;
  SplitMix64 rng_;
  bool exact_;
  std::deque<Capture> captures_;  // newest last; at most latency / period + 2
};

/// One agent's rate gyro.
class Gyro {
 public:
  Gyro(const GyroParams& p, std::uint64_t seed);
  /// The body rate it reads for the true omega_B (one draw per axis per call unless exact).
  Vec3 read(const Vec3& omega_B) {
    if (exact_) return omega_B;
    // Drawn in sequence: the order of a call's arguments is unspecified.
    const double nx = rng_.normal();
    const double ny = rng_.normal();
    const double nz = rng_.normal();
    return omega_B + bias_ + p_.sigma_rad_s * Vec3(nx, ny, nz);
  }
  const Vec3& bias() const { return bias_; }

 private:
  GyroParams p_;
  SplitMix64 rng_;
  bool exact_;
  Vec3 bias_ = Vec3::Zero();
};

}  // namespace bsw
