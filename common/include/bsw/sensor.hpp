// The sensor: how one agent measures a neighbour. Composed into AgentRuntime, the same object in
// the in-process simulator and in the agent process. It is one class whose parameters select
// the model (as the link's do), so that the exact path of the paper's reproduction compiles to
// the measurement itself. Today the only model is exact; noise, rate, latency and a field of
// view are parameters to come.
#pragma once

#include "bsw/airframe.hpp"
#include "bsw/control.hpp"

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

/// The sensor's model. Every field's default is the exact sensor.
struct SensorParams {};

class Sensor {
 public:
  explicit Sensor(const SensorParams& p = {}) : p_(p) {}
  const SensorParams& params() const { return p_; }
  /// Agent i's measurement of a neighbour now, from i's true state and the neighbour's truth as
  /// it was age_s ago (the newest its link delivered; 0 in lockstep and in-process). A real
  /// sensor measures the present, so the neighbour is first carried forward by age_s: exactly
  /// the neighbour's truth when age_s is 0.
  RelativeMeasurement measure(const RigidBodyState& self, const RigidBodyState& other, double age_s) const {
    return age_s > 0.0 ? sense(self, extrapolate(other, age_s)) : sense(self, other);
  }

 private:
  SensorParams p_;
};

}  // namespace bsw
