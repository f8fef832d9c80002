// The leaders' manoeuvre schedule and the formation reference it defines: an origin moving with a
// base velocity plus altitude changes, a scale, and a heading (the formation orientation R_d).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bsw/control.hpp"

namespace bsw {

/// A smooth change of one quantity, starting at its phase's t_start. The profile is the quintic
/// smoothstep, so the reference's acceleration and angular acceleration stay continuous.
struct Maneuver {
  double value = 0.0;     ///< scale: the target scale; altitude: delta z [m, +down]; heading: delta [rad]
  double duration = 1.0;  ///< [s]
};

struct Phase {
  std::string name;
  double t_start = 0.0;
  double t_end = 0.0;  ///< the next phase's t_start, or the run's duration
  std::optional<Maneuver> scale, altitude, heading;
  double max_bearing_error = 1e-3;   ///< pass threshold at t_end
  double max_attitude_error = 1e-2;  ///< pass threshold at t_end
};

struct Schedule {
  Vec3 base_velocity_W = Vec3::Zero();  ///< translation throughout [m/s]
  Vec3 origin_W = Vec3::Zero();         ///< the anchor leader's target at t = 0 [m]
  double initial_scale = 1.0;
  double initial_heading = 0.0;  ///< [rad]
  std::vector<Phase> phases;
};

/// The formation reference at one instant, with first and second time derivatives.
struct FormationState {
  Vec3 origin = Vec3::Zero(), origin_dot = Vec3::Zero(), origin_ddot = Vec3::Zero();
  double scale = 1.0, scale_dot = 0.0, scale_ddot = 0.0;
  double heading = 0.0, heading_dot = 0.0, heading_ddot = 0.0;
  /// R_d(t) as q_WD: the rotation about the world z axis by the heading.
  Quat orientation() const { return yaw_quat(heading); }
};

FormationState evaluate(const Schedule& schedule, double t);

/// The reference of a leader whose target is r_F from the anchor in the nominal shape:
/// p = o + s R_d r_F, with v and a its exact derivatives, Q_d = R_d, omega_d = heading rate.
LeaderReference leader_reference(const FormationState& f, const Vec3& r_F);

/// A held reference (operator HOLD or LAND): the same pose, at rest.
LeaderReference frozen(LeaderReference r);

/// The index of the phase active at t (the last with t_start <= t).
int phase_at(const Schedule& schedule, double t);

}  // namespace bsw
