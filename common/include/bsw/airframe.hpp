// The airframe: the simulated plant of one agent, chosen per scenario (`dynamics:` in the
// scenario file). The controller's output is a typed command (bsw::Command); an airframe latches
// one at the start of each control period (zero-order hold) and integrates its state over the
// period. Frames and units as in quaternion.hpp.
//
// Today one model exists, `double_integrator`: the translational dynamics Theorem 1 assumes
// (p_dot = v, v_dot = u, the commanded acceleration applied exactly), beside the full rigid-body
// attitude dynamics J omega_dot = tau - S(omega) J omega, Q_dot = 1/2 T(Q) omega. It is NOT the
// paper's model (6), which is thrust-coupled: m v_dot = m g e3 - Gamma R(Q)^T e3, so that a
// quadrotor accelerates only by tilting its thrust. That airframe will implement this interface
// and take a thrust-and-torque command.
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
};

/// The plant models a scenario can choose (`dynamics:`).
enum class Dynamics {
  double_integrator,  ///< Theorem 1's translational model + rigid-body attitude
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
  /// Advances x by dt_s under the held command.
  virtual void integrate(RigidBodyState& x, double dt_s) const = 0;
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
  void integrate(RigidBodyState& x, double dt_s) const override;
  Vec3 achieved_accel_W() const override { return accel_W_; }
  const Vec3& held_torque_B() const { return torque_B_; }

 private:
  Mat3 J_;
  Mat3 J_inv_;
  Vec3 accel_W_ = Vec3::Zero();
  Vec3 torque_B_ = Vec3::Zero();
};

std::unique_ptr<Airframe> make_airframe(Dynamics d, const AirframeParams& params);

}  // namespace bsw
