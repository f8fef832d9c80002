// Plant models (eq. 6) integrated with a fixed-step RK4, and the simulated sensor that turns two
// agents' true states into one agent's local measurement of the other.
#pragma once

#include <memory>

#include "bsw/control.hpp"
#include "bsw/quaternion.hpp"

namespace bsw {

/// The true state of one airframe (simulation ground truth).
struct RigidBodyState {
  Vec3 p_W = Vec3::Zero();          ///< position [m]
  Vec3 v_W = Vec3::Zero();          ///< velocity [m/s]
  Quat q_WB = Quat::Identity();     ///< attitude, body to world
  Vec3 omega_B = Vec3::Zero();      ///< body angular velocity [rad/s]
};

/// A controller output as the plant holds it over one control period (zero-order hold).
struct HeldCommand {
  Vec3 accel_W = Vec3::Zero();   ///< translational acceleration held in the world frame [m/s^2]
  Vec3 torque_B = Vec3::Zero();  ///< body torque [N m]
};

struct AirframeParams {
  double mass_kg = 1.0;
  Mat3 inertia = Mat3::Identity();  ///< J [kg m^2], body frame
};

/// A translational + rotational plant. The paper's model is the first; a thrust-coupled
/// quadrotor implements the same interface.
class DynamicsModel {
 public:
  virtual ~DynamicsModel() = default;
  /// Latches a controller output at the start of a control period.
  virtual HeldCommand hold(const RigidBodyState& x, const ControllerOutput& u) const = 0;
  /// Advances the state by dt_s under the held command.
  virtual void integrate(RigidBodyState& x, const HeldCommand& u, double dt_s) const = 0;
};

/// The model of Theorem 1 and (6): p_dot = v, v_dot = u (double integrator), with the full
/// rigid-body attitude dynamics J omega_dot = tau - S(omega) J omega, Q_dot = 1/2 T(Q) omega.
/// The commanded u, given in the formation frame at the hold instant, is held fixed in W.
class PaperModel final : public DynamicsModel {
 public:
  explicit PaperModel(const AirframeParams& airframe);
  HeldCommand hold(const RigidBodyState& x, const ControllerOutput& u) const override;
  /// One RK4 step; the quaternion is renormalised afterwards.
  void integrate(RigidBodyState& x, const HeldCommand& u, double dt_s) const override;

 private:
  Mat3 J_;
  Mat3 J_inv_;
};

/// The simulated sensor of agent i looking at neighbour j: exact bearing, range, relative
/// velocity and relative attitude, expressed in B_i.
RelativeMeasurement sense(const RigidBodyState& self, const RigidBodyState& other);

/// The state dt_s later under constant velocity and body rate (first order). The real-time agent
/// uses it so that its simulated sensor sees a neighbour where it is now, not where its last
/// message left it: a real sensor measures the present.
RigidBodyState extrapolate(const RigidBodyState& x, double dt_s);

/// What an agent broadcasts about itself at the start of a step: its body rate and the
/// acceleration it has been applying (the held command of the previous period), in B.
NeighborBroadcast make_broadcast(const RigidBodyState& x, const HeldCommand& last);

}  // namespace bsw
