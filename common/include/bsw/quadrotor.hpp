// The thrust-coupled quadrotor: the paper's model (6) and the cascade that flies it.
//
// Model (6), in the frames of quaternion.hpp (W with z down, B FRD):
//   m v_dot = m g e3 - Gamma R(Q)^T e3       (R(Q)^T e3 = R_WB e3 = b3, the body z axis in W)
//   J omega_dot = tau - S(omega) J omega,    Q_dot = 1/2 T(Q) omega
// The rotors push along -b3 (up when level); the airframe can accelerate only by tilting b3.
//
// The cascade (this project's; the paper gives the laws for a double integrator, and its (34)
// would make every attitude equal, tilts included, which a quadrotor cannot hold while the
// agents accelerate differently):
//   1. Thrust vector.  The law's acceleration u (formation frame F, law (22), or the leader's
//      tracking law) asks for the rotor force f = m (u - g e3). Its vertical part is kept first
//      (at least thrust_min up, at most thrust_max), its horizontal part is cut to the tilt limit
//      and then to what thrust_max leaves: the tilt never exceeds tilt_max and the demand never
//      asks the impossible, so nothing winds up. The desired thrust axis is b3_d = -f / |f|.
//   2. Collective thrust Gamma = f . (-b3), the demand projected on the axis the airframe has now
//      (as Lee, Leok and McClamroch, CDC 2010): right in the vertical even while tilting.
//   3. Tilt.  The reduced-attitude error e (body frame, the rotation taking b3 onto b3_d, no
//      component about b3) gives a body-rate set-point k_att e, limited to body_rate_max, and a
//      rate loop omega_dot = k_rate (omega_sp - omega) about the body x and y axes (the
//      thrust-vector-to-attitude step of PX4's multicopter controller, without its yaw weighting).
//   4. Heading.  Synchronization in the manner of (34) acts on the heading only: with the
//      headings psi (the twist of Q about the world z axis, quaternion.hpp heading_of) and
//      their rates,
//        psi_ddot_i = -sum_j a_ij [k_q sin((psi_i - psi_j) / 2) + k_omega (psi_dot_i - psi_dot_j)]
//      which is (34) restricted to the z axis; a leader adds the tracking of Q_d's heading
//      ((29)-(33) restricted the same way). It is applied about the body z axis, which leaves b3,
//      hence the thrust direction, untouched.
//   5. Torque tau = S(omega) J omega + J omega_dot, as for (34).
// The airframe clips the thrust to [thrust_min, thrust_max] and each torque component to
// +-torque_max, then passes both through an optional first-order motor lag. What it applied and
// the achieved acceleration (mean over the control period) are what the agent reports.
#pragma once

#include "bsw/quaternion.hpp"

namespace bsw {

/// Standard gravity [m/s^2], along +z of W (z down). The paper gives no value.
constexpr double kGravity = 9.80665;

/// Actuator limits and the attitude loop's gains of one quadrotor (scenario `quadrotor:`).
struct QuadrotorParams {
  double thrust_min_N = 0.0;       ///< collective thrust range [N]
  double thrust_max_N = 20.0;
  double tilt_max_rad = 35.0 * kPi / 180.0;  ///< largest angle between b3 and the world z axis [rad]
  double body_rate_max_rad_s = 3.0;  ///< limit of the tilt loop's rate set-point and of the yaw rate [rad/s]
  Vec3 torque_max_Nm = Vec3::Constant(10.0);  ///< per body axis, |tau_k| <= torque_max_k [N m]
  double motor_time_constant_s = 0.0;  ///< first-order lag of thrust and torque [s]; 0: none
  double k_att = 8.0;              ///< tilt angle to rate set-point [1/s]
  double k_rate = 25.0;            ///< rate error to angular acceleration [1/s]
};

/// The command of the quadrotor airframe (model (6)).
struct ThrustTorque {
  double thrust_N = 0.0;          ///< collective thrust Gamma along -b3 [N]
  Vec3 torque_B = Vec3::Zero();   ///< tau [N m], body frame
};

/// Step 1 of the cascade: the rotor force (formation frame, z down) that realises the
/// acceleration u_F within the thrust range and the tilt limit [N]. Never NaN for finite input;
/// a non-finite u_F gives hover (m g up).
Vec3 limited_thrust_vector_F(const QuadrotorParams& p, double mass_kg, const Vec3& u_F);

/// Step 3's error: the rotation vector (body frame, no z component) that takes the body z axis
/// b3 onto the desired axis b3d_B (given in B, unit). Its norm is the angle [rad]; opposite axes
/// rotate about body x.
Vec3 tilt_error_B(const Vec3& b3d_B);

/// The heading rate psi_dot of an attitude q_WB turning at omega_B: the time derivative of the
/// twist angle about the world z axis [rad/s]. It does not depend on the absolute heading, so an
/// agent can compute it in its own heading frame.
double heading_rate(const Quat& q_WB, const Vec3& omega_B);

/// sin((psi_a - psi_b) / 2) for two headings given as attitudes (their twists about z), with the
/// sign of the shorter way round: the z component of the canonical heading_of(q_b)^-1 heading_of(q_a).
double heading_error(const Quat& q_a, const Quat& q_b);

/// Steps 2-5 for an agent with attitude tilt R_FB (its heading frame F), body rate omega_B, the
/// rotor force f_F of step 1 and the heading acceleration psi_ddot of step 4: the demanded
/// (unclipped) command. *omega_dot_B receives the angular acceleration it asks for.
ThrustTorque cascade(const QuadrotorParams& p, const Mat3& inertia, const Quat& q_FB, const Vec3& omega_B,
                     const Vec3& f_F, double psi_ddot, Vec3* omega_dot_B);

/// How long the airframe takes to realise a commanded acceleration: the tilt loop's step response
/// (e'' + k_rate e' + k_rate k_att e = 0) has its first moment at 1/k_att, and the motor lag adds
/// its time constant [s]. The accelerations a quadrotor broadcasts are the ones it achieved, this
/// much later than asked: the analysis adds it to the feed-forward loop's lag (analysis.hpp).
inline double acceleration_lag_s(const QuadrotorParams& p) { return 1.0 / p.k_att + p.motor_time_constant_s; }

/// The command the airframe applies: the thrust clipped to its range, the torque per axis; a NaN
/// thrust gives thrust_min, a NaN torque component 0.
ThrustTorque clip(const QuadrotorParams& p, const ThrustTorque& demand);

}  // namespace bsw
