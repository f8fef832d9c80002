// The airframe: the simulated plant of one agent, chosen per scenario (`dynamics:` in the
// scenario file). The controller's output is a typed command (bsw::Command); an airframe latches
// one at the start of each control period (zero-order hold) and integrates its state over the
// period. Frames and units as in quaternion.hpp.
//
// Two models exist:
//   `double_integrator`: the translational dynamics Theorem 1 assumes (p_dot = v, v_dot = u, the
//     commanded acceleration applied exactly), beside the full rigid-body attitude dynamics
//     J omega_dot = tau - S(omega) J omega, Q_dot = 1/2 T(Q) omega. It is NOT the paper's (6).
//   `quadrotor`: the paper's model (6) in full, thrust-coupled: m v_dot = m g e3 - Gamma R(Q)^T e3
//     with the same rigid-body rotation, its thrust range, torque limits and optional motor lag
//     (quadrotor.hpp, which also states the cascade that flies it).
#pragma once

#include <memory>
#include <optional>
#include <string>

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

struct AirframeParams {
  double mass_kg = 1.0;             ///< [kg]; the double integrator does not use it
  Mat3 inertia = Mat3::Identity();  ///< J [kg m^2], body frame
  QuadrotorParams quadrotor;        ///< limits and attitude loop; the quadrotor model only
};

/// The plant models a scenario can choose (`dynamics:`).
enum class Dynamics {
  double_integrator,  ///< Theorem 1's translational model + rigid-body attitude
  quadrotor,          ///< the paper's thrust-coupled model (6)
};
const char* to_string(Dynamics d);
/// The model named `name` in a scenario file, or nothing.
std::optional<Dynamics> parse_dynamics(const std::string& name);

class Airframe {
 public:
  virtual ~Airframe() = default;
  virtual Dynamics kind() const = 0;
  /// Latches a controller command at the start of a control period, in the state x it is
  /// computed at. Throws std::invalid_argument for a command type this airframe cannot take.
  virtual void hold(const RigidBodyState& x, const Command& u) = 0;
  /// Advances x by dt_s under the held command (and the airframe's own actuator state).
  virtual void integrate(RigidBodyState& x, double dt_s) = 0;
  /// The world-frame acceleration the airframe actually applied over the period it holds (what
  /// the agent broadcasts as v_dot, law (22)) [m/s^2].
  virtual Vec3 achieved_accel_W() const = 0;
};

/// The double integrator of Theorem 1 with rigid-body attitude dynamics. It takes an
/// AccelerationTorque command; the acceleration, given in the formation frame at the hold
/// instant, is held fixed in W over the period. Integrated by RK4 (exact, in closed form, for the
/// translation); the quaternion is renormalised after each step.
class DoubleIntegratorAirframe final : public Airframe {
 public:
  explicit DoubleIntegratorAirframe(const AirframeParams& params);
  Dynamics kind() const override { return Dynamics::double_integrator; }
  void hold(const RigidBodyState& x, const Command& u) override;
  void integrate(RigidBodyState& x, double dt_s) override;
  Vec3 achieved_accel_W() const override { return accel_W_; }

 private:
  Mat3 J_;
  Mat3 J_inv_;
  Vec3 accel_W_ = Vec3::Zero();
  Vec3 torque_B_ = Vec3::Zero();
};

/// The paper's model (6) (quadrotor.hpp). It takes a ThrustTorque command, clips it to the
/// actuator limits (what it applies: applied()), and integrates position, velocity, attitude,
/// body rate and, with a motor lag, the actual thrust and torque by RK4 over each substep; the
/// quaternion is renormalised after each. A new airframe hovers: its actual thrust starts at m g.
class QuadrotorAirframe final : public Airframe {
 public:
  explicit QuadrotorAirframe(const AirframeParams& params);
  Dynamics kind() const override { return Dynamics::quadrotor; }
  void hold(const RigidBodyState& x, const Command& u) override;
  void integrate(RigidBodyState& x, double dt_s) override;
  /// The mean acceleration over the time integrated since the last hold: (v_now - v_hold) / t.
  Vec3 achieved_accel_W() const override;
  /// The command held: the controller's demand clipped to the limits.
  const ThrustTorque& applied() const { return applied_; }
  /// The rotors' actual thrust and torque now (the applied command itself without a motor lag).
  const ThrustTorque& actual() const { return actual_; }

 private:
  AirframeParams p_;
  Mat3 J_inv_;
  ThrustTorque applied_;
  ThrustTorque actual_;
  Vec3 v_hold_ = Vec3::Zero();
  Vec3 v_now_ = Vec3::Zero();
  double elapsed_s_ = 0.0;
};

std::unique_ptr<Airframe> make_airframe(Dynamics d, const AirframeParams& params);

}  // namespace bsw
